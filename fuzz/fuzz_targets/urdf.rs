//! `cargo fuzz run urdf`: any bytes as a URDF robot description through the
//! XML pre-pass, urdf-rs, the validation and, for a chain, its dynamics,
//! must not panic, hang or overflow the stack. Seeded from `robots/`
//! (`fuzz/seeds/urdf`, made by `.ci/run`).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| taskframe::fuzzing::urdf(data));
