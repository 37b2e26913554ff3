//! The `hemobim` command-line program; everything lives in [`hemobim::cli`].
fn main() -> std::process::ExitCode {
    hemobim::cli::main()
}
