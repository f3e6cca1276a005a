fn main() -> std::process::ExitCode {
    trackdet::cli::main()
}
