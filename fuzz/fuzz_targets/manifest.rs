//! `cargo +nightly fuzz run manifest`: any bytes as a batch manifest through
//! the loader (YAML, entries, sweeps, task paths relative to the fuzz
//! directory), the rendering of its errors, and the expansion of a manifest
//! that loads, must not panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use taskframe::batch::{self, manifest};
use taskframe::source::SourceFile;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let file = SourceFile::new("fuzz.yaml", text);
    // task paths resolve against the examples, so entries can name real tasks
    let base = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../tasks"));
    match manifest::parse(&file, base) {
        Ok(m) => {
            // a plan of at most a few thousand ids: expansion is linear in it
            let _ = batch::expand_owned(&m, |i| i < 4);
        }
        Err(errors) => {
            for e in &errors {
                let _ = manifest::render(&file, e, false);
            }
        }
    }
});
