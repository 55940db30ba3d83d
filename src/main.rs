fn main() -> std::process::ExitCode {
    tintlab::cli::main()
}
