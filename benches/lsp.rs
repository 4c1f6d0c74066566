//! The language server's latency on a keystroke: a 2.6 KB task
//! (`tasks/peg_insertion.task`) changed by one character, from the
//! `didChange` notification to its `publishDiagnostics`, on an in-memory
//! connection, minus the debounce (the target: under 5 ms).
//!
//!   cargo bench --bench lsp

use criterion::{Criterion, criterion_group, criterion_main};
use std::time::Duration;
use taskframe::lsp::{BenchSession, DEBOUNCE};

fn keystroke(c: &mut Criterion) {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tasks/peg_insertion.task"
    ))
    .unwrap();
    // the two texts a keystroke alternates between: a digit changed
    let edited = text.replacen("friction 0.2", "friction 0.3", 1);
    assert_ne!(text, edited);
    let mut s = BenchSession::new(&text);
    let mut flip = false;
    c.bench_function("lsp/keystroke_to_diagnostics_after_debounce", |b| {
        b.iter_custom(|n| {
            let mut total = Duration::ZERO;
            for _ in 0..n {
                flip = !flip;
                let t = s.change(if flip { &edited } else { &text });
                total += t.saturating_sub(DEBOUNCE);
            }
            total
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(5));
    targets = keystroke
}
criterion_main!(benches);
