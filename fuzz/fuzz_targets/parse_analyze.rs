//! `cargo +nightly fuzz run parse_analyze`: any bytes through parse + analysis
//! (+ compile and rendering when clean) must not panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use taskframe::{analysis, compile, diagnostic, files};

fuzz_target!(|data: &[u8]| {
    let (file, bad) = files::source_from_bytes("fuzz.task", data);
    if bad.is_some() {
        return;
    }
    let a = analysis::check(&file);
    for d in &a.diagnostics {
        let _ = diagnostic::render(&file, d, false);
    }
    if !a.has_errors() {
        for t in &a.tasks {
            let _ = serde_json::to_string(&compile::compile(t, "fuzz.task"));
        }
    }
});
