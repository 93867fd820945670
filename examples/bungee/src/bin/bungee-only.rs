//! `bungee-only`: the `hitch` CLI with the bungee family and no other.

fn main() -> std::process::ExitCode {
    hitch_cli::main_with(hitch_scenario::Registry::empty().with(hitch_example_bungee::BungeeFamily))
}
