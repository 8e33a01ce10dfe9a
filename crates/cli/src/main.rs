//! The `gtd` binary; see the `gtd_cli` library for the commands.

fn main() -> std::process::ExitCode {
    gtd_cli::main_entry()
}
