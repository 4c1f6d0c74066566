use std::time::Instant;
fn main() {
    for dir in ["tasks", "tests/fixtures/ok"] {
        for e in std::fs::read_dir(format!("{}/{dir}", env!("CARGO_MANIFEST_DIR"))).unwrap() {
            let p = e.unwrap().path();
            let t = std::fs::read_to_string(&p).unwrap();
            let n = 3000;
            let s = Instant::now();
            for _ in 0..n { assert!(taskframe::syntax::pest_only(std::hint::black_box(&t))); }
            let pest = s.elapsed().as_secs_f64() * 1e6 / n as f64;
            let s = Instant::now();
            for _ in 0..n { let f = taskframe::source::SourceFile::new("x", t.as_str()); std::hint::black_box(taskframe::analysis::check(&f)); }
            let lint = s.elapsed().as_secs_f64() * 1e6 / n as f64;
            println!("{:<28} {:>5} B  pest {pest:6.1} us  lint {lint:6.1} us  ratio {:.2}", p.file_name().unwrap().to_string_lossy(), t.len(), lint / pest);
        }
    }
}
