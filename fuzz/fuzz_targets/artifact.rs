//! `cargo +nightly fuzz run artifact`: any bytes as a compiled artifact
//! through the loader, and an artifact that loads through the runtime's
//! checks and a bounded run, must not panic or hang (the run is capped at
//! 10⁵ plant steps and 2 s of wall clock).
#![no_main]

use libfuzzer_sys::fuzz_target;
use taskframe::{driver, sim};

fuzz_target!(|data: &[u8]| {
    let Ok(artifact) = driver::load_artifact("fuzz.json", data) else {
        return;
    };
    let opts = sim::Options {
        max_steps: Some(100_000),
        deadline: sim::deadline_after(std::time::Instant::now(), 2.0),
        ..sim::Options::default()
    };
    let _ = driver::simulate(&artifact, &opts, &mut |_| {});
});
