//! `cargo fuzz run lsp_reader`: any bytes as the language server's input
//! through its message reader (headers, lengths, bodies, resynchronisation),
//! must not panic, hang or allocate what a header claims.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| taskframe::fuzzing::lsp_reader(data));
