//! Helpers shared by the tests that walk the command line's definition.

/// Every leaf subcommand of `shoal` (not `help`), with its path
/// (`"sim swim"`), from clap's own definition.
pub fn leaves() -> Vec<(String, clap::Command)> {
    let mut cmd = <shoal::cli::Cli as clap::CommandFactory>::command();
    cmd.build();
    let mut out = Vec::new();
    walk(&cmd, String::new(), &mut out);
    out
}

fn walk(cmd: &clap::Command, path: String, out: &mut Vec<(String, clap::Command)>) {
    let subs: Vec<_> = cmd
        .get_subcommands()
        .filter(|s| s.get_name() != "help")
        .collect();
    if subs.is_empty() {
        out.push((path.clone(), cmd.clone()));
    }
    for s in subs {
        let p = if path.is_empty() {
            s.get_name().to_string()
        } else {
            format!("{path} {}", s.get_name())
        };
        walk(s, p, out);
    }
}
