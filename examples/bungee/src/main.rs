//! `bungee`: the whole `hitch` CLI with the bungee family beside hitch's own.

fn main() -> std::process::ExitCode {
    hitch_cli::main_with(hitch_scenario::Registry::standard().with(hitch_example_bungee::BungeeFamily))
}
