//! `cargo xtask docs [--write]`: the README's examples against the current build, so they
//! cannot go stale.
//!
//! - Every `console` block: each `$ gtd …` line is run with the release binary and its stdout
//!   compared with the lines under it. A line that is only `…` stands for any number of lines;
//!   wall times (`506.4 ms`) are not compared. The commands run in a scratch folder under
//!   `target/` that sees the repository's files (and `../shared`) at the paths the README
//!   uses, so `-o rocks/` writes there, not into the checkout.
//! - The pictures the README shows ([`PICTURES`]) must be the bytes the example's run wrote.
//! - Every `gtd …` line of the `sh` blocks must parse: run with `--help` appended, it must be
//!   accepted (an unknown option, subcommand or bad value is a usage error).
//!
//! `--write` rewrites the console blocks from what the build prints (keeping each block's
//! `…` elision: as many lines before and after it as before) and copies the pictures, for a
//! deliberate change of the outputs; the diff shows what changed. Needs `../shared/data`
//! (`$GTD_DATA_DIR` is not used: the README's paths are literal). The binary is `$GTD_BIN`,
//! else the release build of `gtd-cli`.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::{cargo, run_cmd, workspace_root};

/// The documents whose examples are checked.
pub const DOCUMENTS: [&str; 1] = ["README.md"];

/// Pictures a document shows and the file (in the scratch folder) an example writes them to.
pub const PICTURES: [(&str, &str); 1] = [(
    "docs/images/artificial_rocks_oblique.png",
    "rocks/graspability_oblique.png",
)];

/// The elision line of a console block.
const ELLIPSIS: &str = "…";

/// One `$ gtd …` command of a console block and the output the document shows.
#[derive(Debug, Clone, PartialEq)]
pub struct Example {
    /// The command line after `$ `.
    pub command: String,
    /// The output lines shown (with `…` lines).
    pub expected: Vec<String>,
}

/// A fenced block of a document: its kind (`console`, `sh`, …) and its lines, with the index of
/// its first content line in the document.
#[derive(Debug, Clone, PartialEq)]
pub struct Block {
    /// The info string after the opening fence.
    pub kind: String,
    /// Index (0-based) of the first line inside the fence.
    pub first_line: usize,
    /// The lines inside the fence.
    pub lines: Vec<String>,
}

/// The fenced blocks of a Markdown text.
pub fn blocks(text: &str) -> Vec<Block> {
    let mut out = Vec::new();
    let mut open: Option<Block> = None;
    for (n, line) in text.lines().enumerate() {
        let fence = line.trim_start().starts_with("```");
        match (&mut open, fence) {
            (None, true) => {
                open = Some(Block {
                    kind: line.trim_start().trim_start_matches('`').trim().to_string(),
                    first_line: n + 1,
                    lines: Vec::new(),
                })
            }
            (Some(_), true) => out.extend(open.take()),
            (Some(b), false) => b.lines.push(line.to_string()),
            (None, false) => {}
        }
    }
    out
}

/// The examples of a console block: each `$ ` line and the lines up to the next one.
pub fn examples(block: &Block) -> Vec<Example> {
    let mut out: Vec<Example> = Vec::new();
    for line in &block.lines {
        if let Some(command) = line.strip_prefix("$ ") {
            out.push(Example {
                command: command.trim().to_string(),
                expected: Vec::new(),
            });
        } else if let Some(last) = out.last_mut() {
            last.expected.push(line.clone());
        }
    }
    out
}

/// A line with its wall times masked: every number directly followed by ` ms` becomes `#`.
pub fn mask_times(line: &str) -> String {
    let mut out = String::with_capacity(line.len());
    let mut rest = line;
    while let Some(at) = rest.find(" ms") {
        let head = &rest[..at];
        let digits = head
            .chars()
            .rev()
            .take_while(|c| c.is_ascii_digit() || *c == '.')
            .count();
        let number_start = head.len() - digits;
        if digits > 0 && head[number_start..].chars().any(|c| c.is_ascii_digit()) {
            out.push_str(&head[..number_start]);
            out.push('#');
        } else {
            out.push_str(head);
        }
        out.push_str(" ms");
        rest = &rest[at + 3..];
    }
    out.push_str(rest);
    out.trim_end().to_string()
}

fn is_ellipsis(line: &str) -> bool {
    line.trim() == ELLIPSIS
}

/// Whether `actual` is what `expected` shows: line by line, times masked, an `…` line
/// matching any number of lines.
pub fn matches(expected: &[String], actual: &[String]) -> bool {
    let e: Vec<String> = expected.iter().map(|l| mask_times(l)).collect();
    let a: Vec<String> = actual.iter().map(|l| mask_times(l)).collect();
    // reachable[j]: the expected lines so far can match the first j actual lines.
    let mut reachable = vec![false; a.len() + 1];
    reachable[0] = true;
    for line in &e {
        let mut next = vec![false; a.len() + 1];
        if is_ellipsis(line) {
            let mut any = false;
            for j in 0..=a.len() {
                any |= reachable[j];
                next[j] = any;
            }
        } else {
            for j in 0..a.len() {
                next[j + 1] = reachable[j] && a[j] == *line;
            }
        }
        reachable = next;
    }
    reachable[a.len()]
}

/// The block lines `--write` puts in place of `expected` for `actual`: the actual output,
/// elided as `expected` was (as many lines before its first `…` and after its last one; the
/// `…` line keeps its indentation). A shown line whose only difference is a wall time is
/// kept as it was, so rewriting does not churn.
pub fn rewrite(expected: &[String], actual: &[String]) -> Vec<String> {
    let first = expected.iter().position(|l| is_ellipsis(l));
    let last = expected.iter().rposition(|l| is_ellipsis(l));
    let mut lines: Vec<String> = match (first, last) {
        (Some(f), Some(l)) if f + (expected.len() - l - 1) < actual.len() => {
            let tail = expected.len() - l - 1;
            let mut v = actual[..f].to_vec();
            v.push(expected[f].clone());
            v.extend_from_slice(&actual[actual.len() - tail..]);
            v
        }
        _ => actual.to_vec(),
    };
    for line in &mut lines {
        if let Some(old) = expected
            .iter()
            .find(|old| !is_ellipsis(old) && mask_times(old) == mask_times(line))
        {
            line.clone_from(old);
        }
    }
    lines
}

/// The scratch folder in which examples run: a fresh `target/docs-examples/run` with a link to
/// each top-level entry of the repository (except `target`) and `../shared` beside it.
fn scratch(root: &Path) -> Result<PathBuf, String> {
    let base = root.join("target/docs-examples");
    let run = base.join("run");
    let err = |what: &str, p: &Path, e: std::io::Error| format!("{what} {}: {e}", p.display());
    if base.exists() {
        std::fs::remove_dir_all(&base).map_err(|e| err("cannot remove", &base, e))?;
    }
    std::fs::create_dir_all(&run).map_err(|e| err("cannot create", &run, e))?;
    let entries = std::fs::read_dir(root).map_err(|e| err("cannot list", root, e))?;
    for entry in entries.flatten() {
        let name = entry.file_name();
        if name == "target" || name == ".git" {
            continue;
        }
        let link = run.join(&name);
        std::os::unix::fs::symlink(entry.path(), &link)
            .map_err(|e| err("cannot link", &link, e))?;
    }
    let shared = root.join("../shared");
    if shared.exists() {
        let link = base.join("shared");
        std::os::unix::fs::symlink(&shared, &link).map_err(|e| err("cannot link", &link, e))?;
    }
    Ok(run)
}

/// The words of a command line (no quoting in the documents' examples).
fn words(command: &str) -> Result<Vec<String>, String> {
    if command.contains(['"', '\'', '\\', '|', '`', '$']) {
        return Err(format!(
            "`{command}`: quoting, pipes and variables are not supported in checked examples"
        ));
    }
    Ok(command.split_whitespace().map(str::to_string).collect())
}

/// Runs one example in `dir`; its stdout lines.
fn run_example(gtd: &Path, dir: &Path, command: &str) -> Result<Vec<String>, String> {
    let words = words(command)?;
    let Some(("gtd", args)) = words.split_first().map(|(a, b)| (a.as_str(), b)) else {
        return Err(format!("`{command}`: a console example must run `gtd`"));
    };
    let out = Command::new(gtd)
        .args(args)
        .current_dir(dir)
        .output()
        .map_err(|e| format!("{}: {e}", gtd.display()))?;
    if !out.status.success() {
        return Err(format!(
            "`{command}` failed ({}): {}",
            out.status,
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    Ok(String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(str::to_string)
        .collect())
}

/// The `gtd` invocations of an `sh` block line (after comments, `;`/`&&`, environment
/// assignments and redirections are taken off; `[--opt]` counts as `--opt`).
pub fn sh_invocations(line: &str) -> Vec<Vec<String>> {
    let code = match line.find(" #") {
        Some(at) => &line[..at],
        None if line.trim_start().starts_with('#') => "",
        None => line,
    };
    code.split(';')
        .flat_map(|part| part.split("&&"))
        .filter_map(|part| {
            let part = part.split('>').next().unwrap_or_default();
            let mut words = part
                .split_whitespace()
                .skip_while(|w| w.contains('=') && !w.starts_with('-'))
                .map(|w| w.trim_matches(|c| c == '[' || c == ']').to_string())
                .filter(|w| !w.is_empty());
            (words.next()? == "gtd").then(|| words.collect())
        })
        .collect()
}

/// Runs the check (or, with `--write`, the rewrite).
pub fn run(args: &[String]) -> Result<(), String> {
    let write = match args {
        [] => false,
        [flag] if flag == "--write" => true,
        _ => return Err("usage: cargo xtask docs [--write]".into()),
    };
    let root = workspace_root();
    let shared_data = root.join("../shared/data");
    if !shared_data.is_dir() {
        return Err(format!(
            "{} is missing: the README's examples run on the real clouds",
            shared_data.display()
        ));
    }
    let gtd = match std::env::var_os("GTD_BIN") {
        Some(bin) => PathBuf::from(bin),
        None => {
            run_cmd(cargo().args(["build", "--release", "-p", "gtd-cli"]))?;
            root.join("target/release/gtd")
        }
    };
    let dir = scratch(&root)?;
    let mut failures = Vec::new();
    let mut checked = 0;
    for doc in DOCUMENTS {
        let path = root.join(doc);
        let text = std::fs::read_to_string(&path).map_err(|e| format!("{doc}: {e}"))?;
        let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
        // Rewrites go bottom-up so earlier line numbers stay valid.
        let mut edits: Vec<(usize, usize, Vec<String>)> = Vec::new();
        for block in blocks(&text) {
            match block.kind.as_str() {
                "console" => {
                    let mut line = block.first_line;
                    let mut new_block = Vec::new();
                    for ex in examples(&block) {
                        let actual = run_example(&gtd, &dir, &ex.command)?;
                        checked += 1;
                        new_block.push(format!("$ {}", ex.command));
                        if matches(&ex.expected, &actual) {
                            new_block.extend(ex.expected.iter().cloned());
                        } else {
                            failures.push(format!(
                                "{doc}:{}: `{}` prints\n{}\nbut the document shows\n{}",
                                line + 1,
                                ex.command,
                                indent(&actual),
                                indent(&ex.expected)
                            ));
                            new_block.extend(rewrite(&ex.expected, &actual));
                        }
                        line += 1 + ex.expected.len();
                    }
                    edits.push((block.first_line, block.lines.len(), new_block));
                }
                "sh" => {
                    for (n, line) in block.lines.iter().enumerate() {
                        for invocation in sh_invocations(line) {
                            checked += 1;
                            let out = Command::new(&gtd)
                                .args(&invocation)
                                .arg("--help")
                                .current_dir(&dir)
                                .output()
                                .map_err(|e| format!("{}: {e}", gtd.display()))?;
                            if !out.status.success() {
                                failures.push(format!(
                                    "{doc}:{}: `gtd {}` is not accepted: {}",
                                    block.first_line + n + 1,
                                    invocation.join(" "),
                                    String::from_utf8_lossy(&out.stderr).trim()
                                ));
                            }
                        }
                    }
                }
                _ => {}
            }
        }
        if write {
            for (start, len, new_block) in edits.into_iter().rev() {
                lines.splice(start..start + len, new_block);
            }
            let mut new_text = lines.join("\n");
            new_text.push('\n');
            if new_text != text {
                std::fs::write(&path, new_text).map_err(|e| format!("{doc}: {e}"))?;
                eprintln!("xtask docs: rewrote the console blocks of {doc}");
            }
        }
    }
    for (picture, produced) in PICTURES {
        let new = std::fs::read(dir.join(produced)).map_err(|e| {
            format!("{produced} (for {picture}) was not written by the examples: {e}")
        })?;
        let path = root.join(picture);
        let old = std::fs::read(&path).unwrap_or_default();
        checked += 1;
        if old != new {
            if write {
                std::fs::write(&path, &new).map_err(|e| format!("{picture}: {e}"))?;
                eprintln!("xtask docs: wrote {picture}");
            } else {
                failures.push(format!(
                    "{picture} is not the {produced} the example writes now"
                ));
            }
        }
    }
    if failures.is_empty() || write {
        eprintln!(
            "xtask docs: {checked} examples and pictures checked{}",
            if write && !failures.is_empty() {
                format!(", {} brought up to date", failures.len())
            } else {
                String::new()
            }
        );
        Ok(())
    } else {
        Err(format!(
            "{} stale example(s) or picture(s):\n\n{}\n\nIf the change of output is intended: cargo xtask docs --write (and review the diff)",
            failures.len(),
            failures.join("\n\n")
        ))
    }
}

fn indent(lines: &[String]) -> String {
    lines
        .iter()
        .map(|l| format!("    | {l}"))
        .collect::<Vec<_>>()
        .join("\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(lines: &[&str]) -> Vec<String> {
        lines.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn times_are_masked_and_nothing_else() {
        assert_eq!(
            mask_times("72 targets; 506.4 ms"),
            mask_times("72 targets; 201 ms")
        );
        assert_ne!(
            mask_times("72 targets; 5 ms"),
            mask_times("71 targets; 5 ms")
        );
        assert_eq!(mask_times("rms 12"), "rms 12");
        assert_eq!(mask_times("took . ms"), "took . ms");
    }

    #[test]
    fn an_ellipsis_line_matches_any_number_of_lines() {
        let expected = v(&["a", "…", "z"]);
        assert!(matches(&expected, &v(&["a", "z"])));
        assert!(matches(&expected, &v(&["a", "b", "c", "z"])));
        assert!(!matches(&expected, &v(&["a", "b"])));
        assert!(!matches(&expected, &v(&["b", "z"])));
        assert!(matches(&v(&["x", "   …"]), &v(&["x", "1", "2"])));
        assert!(matches(&v(&["t 1.0 ms"]), &v(&["t 9.9 ms"])));
        assert!(!matches(&v(&["a"]), &v(&["a", "b"])));
    }

    #[test]
    fn rewrite_keeps_the_elision_and_unchanged_times() {
        let expected = v(&["head 1 ms", "h2", "…", "tail"]);
        let actual = v(&["head 7 ms", "H2", "x", "y", "tail2"]);
        assert_eq!(
            rewrite(&expected, &actual),
            v(&["head 1 ms", "H2", "…", "tail2"])
        );
        // Too short to elide: the whole output.
        assert_eq!(rewrite(&expected, &v(&["a", "b"])), v(&["a", "b"]));
        let new = rewrite(&expected, &actual);
        assert!(matches(&new, &actual));
    }

    #[test]
    fn console_blocks_split_into_commands_and_outputs() {
        let text = "x\n```console\n$ gtd a\n1\n2\n$ gtd b\n```\n```sh\ngtd c\n```\n";
        let b = blocks(text);
        assert_eq!(b.len(), 2);
        assert_eq!(b[0].kind, "console");
        assert_eq!(b[0].first_line, 2);
        let ex = examples(&b[0]);
        assert_eq!(ex[0].command, "gtd a");
        assert_eq!(ex[0].expected, v(&["1", "2"]));
        assert_eq!(ex[1].expected, Vec::<String>::new());
    }

    #[test]
    fn sh_lines_yield_their_gtd_invocations() {
        assert_eq!(
            sh_invocations("gtd render out/  ;  gtd view out/ -o view.html"),
            vec![
                v(&["render", "out/"]),
                v(&["view", "out/", "-o", "view.html"])
            ]
        );
        assert_eq!(
            sh_invocations("gtd config --preset scenario2 > my.toml    # a config"),
            vec![v(&["config", "--preset", "scenario2"])]
        );
        assert_eq!(
            sh_invocations("ROS_DOMAIN_ID=0 gtd node --input /points   # QoS"),
            vec![v(&["node", "--input", "/points"])]
        );
        assert_eq!(
            sh_invocations("gtd detect rec/ -o out/ [--maps]"),
            vec![v(&["detect", "rec/", "-o", "out/", "--maps"])]
        );
        assert!(sh_invocations("cargo run --release -- demo").is_empty());
        assert!(sh_invocations("# gtd detect").is_empty());
    }
}
