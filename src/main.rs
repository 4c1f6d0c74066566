//! The `taskframe` command: [`taskframe::cli::main`], on mimalloc.

/// mimalloc, not the system allocator: a batch compiles each case (a cloned
/// AST, a checked task, an artifact: thousands of small allocations) on
/// every thread, and with glibc's allocator that was a sixth of a batch's
/// CPU; with mimalloc the 1,000-case force_robustness batch takes 15 % less
/// (`cargo bench --bench batch`, docs/development.md).
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> std::process::ExitCode {
    taskframe::cli::main()
}
