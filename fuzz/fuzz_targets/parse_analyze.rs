//! `cargo +nightly fuzz run parse_analyze`: any bytes as a task file through
//! lint (parse, analysis, the bias QPs, the work estimate), the rendering of
//! every diagnostic, and compile of every task that lints clean, must not
//! panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use taskframe::{diagnostic, driver, source::SourceFile};

fuzz_target!(|data: &[u8]| {
    let file = SourceFile::from_bytes("fuzz.task", data);
    if file.not_utf8().is_some() {
        return;
    }
    let a = driver::lint(&file);
    for d in &a.diagnostics {
        let _ = diagnostic::render(&file, d, false);
    }
    if !a.has_errors() {
        for t in &a.tasks {
            let (artifact, _) = driver::compile(t, &file);
            let _ = serde_json::to_string(&artifact);
        }
    }
});
