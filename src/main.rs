fn main() -> std::process::ExitCode {
    taskframe::cli::main()
}
