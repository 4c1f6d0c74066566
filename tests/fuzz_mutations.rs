//! The URDF and language-server fuzz targets' bodies (`taskframe::fuzzing`)
//! over seeded mutations of real inputs, on stable Rust in every test run:
//! the shipped robots with bytes flipped, ranges cut, copied or swapped,
//! numbers replaced by NaN, ±∞, huge, negative or malformed ones, elements
//! nested deep; and a client's message stream cut, reframed and corrupted.
//! libFuzzer runs the same bodies for a bounded time in CI (`.ci/run`);
//! this keeps a fixed, deterministic share of that search in `cargo test`.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const TOKENS: &[&str] = &[
    "NaN",
    "inf",
    "-inf",
    "1e300",
    "-1e300",
    "-1",
    "0",
    "1e-320",
    "",
    "\"",
    "<",
    ">",
    "/>",
    "</link>",
    "<link name=\"x\"/>",
    "<joint name=\"j\" type=\"revolute\">",
    "&amp;",
    "&#0;",
    "<!DOCTYPE a [<!ENTITY e \"e\">]>",
    "<![CDATA[",
    "\u{0}",
    "µ",
    "\r",
    "\n",
];

fn mutate(rng: &mut ChaCha8Rng, seed: &[u8]) -> Vec<u8> {
    let mut b = seed.to_vec();
    for _ in 0..rng.random_range(1..6) {
        let n = b.len().max(1);
        let at = rng.random_range(0..n).min(b.len());
        match rng.random_range(0..7) {
            0 if !b.is_empty() => {
                let i = rng.random_range(0..b.len());
                b[i] ^= 1 << rng.random_range(0..8);
            }
            1 => {
                let end = (at + rng.random_range(0..64)).min(b.len());
                b.drain(at..end);
            }
            2 => {
                let t = TOKENS[rng.random_range(0..TOKENS.len())];
                b.splice(at..at, t.bytes());
            }
            3 => {
                // a number's text replaced: after `="` or a space inside a value
                let t = TOKENS[rng.random_range(0..6)];
                if let Some(q) = b[at..].iter().position(|&c| c == b'"') {
                    let s = at + q + 1;
                    let e = b[s..]
                        .iter()
                        .position(|&c| c == b' ' || c == b'"')
                        .map_or(s, |k| s + k);
                    b.splice(s..e, t.bytes());
                }
            }
            4 => {
                let end = (at + rng.random_range(0..400)).min(b.len());
                let copy = b[at..end].to_vec();
                let to = rng.random_range(0..=b.len());
                b.splice(to..to, copy);
            }
            5 => b.truncate(at),
            _ => {
                let depth = rng.random_range(1..80);
                let wrap = format!("{}{}", "<visual>".repeat(depth), "</visual>".repeat(depth));
                b.splice(at..at, wrap.bytes());
            }
        }
    }
    b
}

#[test]
fn urdf_loading_survives_mutations_of_the_shipped_robots() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut seeds = Vec::new();
    for f in [
        "robots/ur5e.urdf",
        "robots/panda.urdf",
        "robots/two_link.urdf",
        "tests/fixtures/urdf/base.urdf",
    ] {
        seeds.push(std::fs::read(dir.join(f)).unwrap());
    }
    let mut rng = ChaCha8Rng::seed_from_u64(35);
    let mut chains = 0;
    for k in 0..3000 {
        let input = mutate(&mut rng, &seeds[k % seeds.len()]);
        taskframe::fuzzing::urdf(&input);
        if let Ok(t) = std::str::from_utf8(&input)
            && taskframe::dynamics::urdf::chain(t, "base_link", "tool0").is_ok()
        {
            chains += 1;
        }
    }
    // the mutations keep some descriptions whole: the search reaches the dynamics
    assert!(
        chains >= 20,
        "{chains} mutated descriptions still gave a chain"
    );
}

#[test]
fn the_lsp_reader_survives_mutations_of_a_client_stream() {
    let frame = |body: &str| format!("Content-Length: {}\r\n\r\n{body}", body.len());
    let stream: String = [
        r#"{"jsonrpc":"2.0","id":1,"method":"initialize","params":{"capabilities":{}}}"#,
        r#"{"jsonrpc":"2.0","method":"initialized","params":{}}"#,
        r#"{"jsonrpc":"2.0","method":"textDocument/didOpen","params":{"textDocument":{"uri":"file:///a.task","languageId":"taskframe","version":1,"text":"task a {\n}\n"}}}"#,
        r#"{"jsonrpc":"2.0","id":2,"method":"textDocument/hover","params":{"textDocument":{"uri":"file:///a.task"},"position":{"line":0,"character":5}}}"#,
        r#"{"jsonrpc":"2.0","id":3,"method":"shutdown"}"#,
        r#"{"jsonrpc":"2.0","method":"exit"}"#,
    ]
    .iter()
    .map(|b| frame(b))
    .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(36);
    for _ in 0..5000 {
        let input = mutate(&mut rng, stream.as_bytes());
        taskframe::fuzzing::lsp_reader(&input);
    }
    // and the claimed lengths that found the defects
    for claim in [
        "18446744073709551615",
        "1000000000",
        "99999999999999999999999",
        "-1",
        "0x10",
    ] {
        let s = format!("Content-Length: {claim}\r\n\r\n{stream}");
        taskframe::fuzzing::lsp_reader(s.as_bytes());
    }
}

/// What the fuzzers found (`tests/fixtures/fuzz/{urdf,lsp_reader}/`), kept as
/// regressions: each answered without a panic.
#[test]
fn inputs_the_fuzzers_found_stay_answered() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/fuzz");
    let mut n = 0;
    for (target, body) in [
        ("urdf", taskframe::fuzzing::urdf as fn(&[u8])),
        ("lsp_reader", taskframe::fuzzing::lsp_reader),
    ] {
        let Ok(dir) = std::fs::read_dir(root.join(target)) else {
            continue;
        };
        for f in dir {
            body(&std::fs::read(f.unwrap().path()).unwrap());
            n += 1;
        }
    }
    assert!(n >= 1);
}
