//! The bodies of the fuzz targets that check a surface end to end
//! (`fuzz/fuzz_targets/`), here so that the same code runs under
//! libFuzzer (`cargo fuzz run`, in CI for a bounded time) and under the
//! stable mutation test of `tests/fuzz_mutations.rs`. Each must return,
//! for any bytes, without a panic, a hang or unbounded memory.

/// Any bytes as a robot description: validated and, when it gives a chain
/// between its first and last link, its dynamics evaluated at a pose.
pub fn urdf(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    // the link names as written (a cheap scan: the parser decides)
    let names: Vec<&str> = text
        .match_indices("<link name=\"")
        .filter_map(|(i, m)| {
            let rest = &text[i + m.len()..];
            rest.find('"').map(|end| &rest[..end])
        })
        .collect();
    let (Some(base), Some(tip)) = (names.first(), names.last()) else {
        let _ = crate::dynamics::urdf::chain(text, "base", "tip");
        return;
    };
    if let Ok(chain) = crate::dynamics::urdf::chain(text, base, tip) {
        let q: Vec<f64> = (0..chain.dof()).map(|k| 0.1 * k as f64 - 0.2).collect();
        let h = chain.mass_matrix(&q);
        let _ = h.cholesky();
        let _ = chain.jacobian(&q);
    }
}

/// Any bytes as what a client sends the language server: every message read
/// until the input ends. Each read consumes input or ends it, so this stops.
pub fn lsp_reader(data: &[u8]) {
    let mut r = crate::lsp::transport::Reader::new(data);
    loop {
        match r.read() {
            crate::lsp::transport::Incoming::End => return,
            m => {
                let _ = m.into_message();
            }
        }
    }
}
