//! The `hitch` binary: the CLI of [`hitch_cli`] with hitch's own plant families.

fn main() -> std::process::ExitCode {
    hitch_cli::main_with(hitch_scenario::Registry::standard())
}
