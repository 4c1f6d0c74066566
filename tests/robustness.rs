//! Malformed input of any kind gives diagnostics, never a panic: example task
//! files are mutated at random (cuts, splices of grammar tokens, duplicated
//! lines, byte flips) and run through parse + analysis (+ compile when clean).

use proptest::prelude::*;
use taskframe::driver;
use taskframe::source::SourceFile;

const TOKENS: &[&str] = &[
    "{",
    "}",
    "[",
    "]",
    "(",
    ")",
    ";",
    "\n",
    "=",
    "->",
    "|",
    "*",
    "/",
    "-",
    "mm",
    "N*m",
    "rev",
    "kHz",
    "vz",
    "wz",
    "fz",
    "tz",
    "natural",
    "artificial",
    "free",
    "phase",
    "frame",
    "until",
    "timeout",
    "abort when",
    "within x2",
    "estimate",
    "1e309",
    "0",
    "-0",
    "nan",
    "in [2 N, 1 N]",
    "prefer",
    "ramp(0, 1, 0)",
    "polyline [[0,0]] mm",
    "friction fx = 0.2 * |fz|",
    "#",
    "\"",
    "done",
    "fail",
    "along [0,0,0]",
    "x2",
    "µ",
    "\u{0}",
];

fn examples() -> Vec<String> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tasks");
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "task"))
        .map(|p| std::fs::read_to_string(p).unwrap())
        .collect();
    v.sort();
    v
}

#[derive(Debug, Clone)]
enum Mutation {
    Cut(usize, usize),
    Insert(usize, usize),
    DupLine(usize),
    Flip(usize, u8),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), 0..40usize).prop_map(|(a, n)| Mutation::Cut(a, n)),
        (any::<usize>(), 0..TOKENS.len()).prop_map(|(a, t)| Mutation::Insert(a, t)),
        any::<usize>().prop_map(Mutation::DupLine),
        (any::<usize>(), any::<u8>()).prop_map(|(a, b)| Mutation::Flip(a, b)),
    ]
}

fn apply(text: &str, muts: &[Mutation]) -> Vec<u8> {
    let mut b = text.as_bytes().to_vec();
    for m in muts {
        let n = b.len().max(1);
        match m {
            Mutation::Cut(a, len) => {
                let s = a % n;
                let e = (s + len).min(b.len());
                b.drain(s.min(b.len())..e);
            }
            Mutation::Insert(a, t) => {
                let s = (a % n).min(b.len());
                b.splice(s..s, TOKENS[*t].bytes());
            }
            Mutation::DupLine(a) => {
                let lines: Vec<&[u8]> = b.split(|c| *c == b'\n').collect();
                let i = a % lines.len();
                let mut out = Vec::new();
                for (k, l) in lines.iter().enumerate() {
                    out.extend_from_slice(l);
                    out.push(b'\n');
                    if k == i {
                        out.extend_from_slice(l);
                        out.push(b'\n');
                    }
                }
                b = out;
            }
            Mutation::Flip(a, v) => {
                if !b.is_empty() {
                    let i = a % b.len();
                    b[i] = *v;
                }
            }
        }
    }
    b
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn mutated_tasks_never_panic(which in 0..5usize, muts in proptest::collection::vec(mutation(), 1..6)) {
        let ex = examples();
        let bytes = apply(&ex[which % ex.len()], &muts);
        let file = SourceFile::from_bytes("mutated.task", &bytes);
        if file.not_utf8().is_some() {
            return Ok(());
        }
        let a = driver::analyse(&file);
        for d in &a.diagnostics {
            prop_assert!(d.span.start <= d.span.end && d.span.end <= file.text.len() + 1);
            let _ = taskframe::diagnostic::render(&file, d, false);
            let _ = taskframe::diagnostic::to_json(&file, d);
        }
        if !a.has_errors() {
            for t in &a.tasks {
                let (c, diags) = driver::compile(t, &file);
                prop_assert!(serde_json::to_string(&c).is_ok());
                for d in &diags {
                    prop_assert!(d.span.start <= d.span.end && d.span.end <= file.text.len() + 1);
                    let _ = taskframe::diagnostic::render(&file, d, false);
                }
            }
        }
    }

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        let _ = driver::analyse(&SourceFile::from_bytes("noise.task", &bytes));
    }
}

/// A seeded sweep that also proves the mutations reach analysis and compile,
/// not only the parser.
#[test]
fn seeded_mutations_reach_every_phase() {
    let ex = examples();
    let mut state: u64 = 0x9e3779b97f4a7c15;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state as usize
    };
    let (mut parsed, mut compiled) = (0, 0);
    let n = 3000;
    for _ in 0..n {
        let which = next() % ex.len();
        let m = match next() % 4 {
            0 => Mutation::Cut(next(), next() % 8),
            1 => Mutation::Insert(next(), next() % TOKENS.len()),
            2 => Mutation::DupLine(next()),
            _ => Mutation::Flip(next(), b"0123456789 .-"[next() % 13]),
        };
        let bytes = apply(&ex[which], &[m]);
        let file = SourceFile::from_bytes("m.task", &bytes);
        if file.not_utf8().is_some() {
            continue;
        }
        let a = driver::analyse(&file);
        if !a
            .diagnostics
            .iter()
            .any(|d| d.code == taskframe::rules::SYNTAX)
        {
            parsed += 1;
        }
        if !a.has_errors() {
            for t in &a.tasks {
                serde_json::to_string(&driver::compile(t, &file).0).unwrap();
                compiled += 1;
            }
        }
    }
    assert!(parsed > n / 5, "only {parsed} of {n} mutants parsed");
    assert!(compiled > n / 20, "only {compiled} of {n} mutants compiled");
}

/// Pathological nesting and operator chains end in a diagnostic, not a stack
/// overflow (this runs on a test thread's small stack).
#[test]
fn deep_nesting_and_long_chains_are_diagnostics() {
    let wrap = |e: String| format!("task t {{\n plant cartesian {{ mass {e} }}\n}}\n");
    let n = 100_000;
    let cases = [
        wrap(format!("{}1 kg{}", "(".repeat(n), ")".repeat(n))),
        wrap(format!("{}1 kg{}", "[".repeat(n), "]".repeat(n))),
        wrap(format!("{}1 kg{}", "|".repeat(n), "|".repeat(n))),
        wrap(format!("1 kg{}", " + 1 kg".repeat(n))),
        // `\` continues a line: the operators of all its lines are one chain
        wrap(format!("1 kg{}", " + 1 kg \\\n".repeat(n))),
        wrap(format!("2{}", " ^ 2".repeat(n))),
        wrap(format!("{}1 kg", "-".repeat(n))),
    ];
    for text in cases {
        let a = driver::analyse(&SourceFile::new("deep.task", text));
        assert_eq!(a.diagnostics[0].code, taskframe::rules::SYNTAX);
    }
    // within the limits, nesting works
    let ok = wrap(format!("{}1 kg{}", "(".repeat(40), ")".repeat(40)));
    let a = driver::analyse(&SourceFile::new("ok.task", ok));
    assert!(
        a.diagnostics
            .iter()
            .all(|d| d.code != taskframe::rules::SYNTAX),
        "{:?}",
        a.diagnostics
    );
}

/// A UTF-8 byte-order mark (some Windows editors write one) is skipped, and
/// the file means what it says without it.
#[test]
fn a_byte_order_mark_is_skipped() {
    for text in examples() {
        let with = format!("\u{feff}{text}");
        let a = driver::lint(&SourceFile::new("bom.task", with));
        let b = driver::lint(&SourceFile::new("plain.task", text));
        let codes = |x: &taskframe::analysis::Analysis| {
            x.diagnostics.iter().map(|d| d.code.0).collect::<Vec<_>>()
        };
        assert_eq!(codes(&a), codes(&b));
        assert_eq!(a.tasks.len(), b.tasks.len());
    }
}
