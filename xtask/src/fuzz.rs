//! `cargo xtask fuzz --seconds N [TARGET…]`: runs each fuzz target of `fuzz/` (cargo-fuzz,
//! libFuzzer) for N seconds, one after the other on one job, and fails when one crashed.
//!
//! Needs `cargo install cargo-fuzz`. The toolchain is stable, so cargo fuzz runs with
//! `RUSTC_BOOTSTRAP=1` (libFuzzer's instrumentation takes `-Z` flags). Each run reads the seed
//! corpus `fuzz/corpus/<target>/` and writes the inputs it discovers to a scratch directory
//! (`fuzz/target/corpus-scratch/<target>`, the first corpus directory libFuzzer is given), so
//! the seeds in git stay as they are. Crashing inputs land in `fuzz/artifacts/<target>/`.
//!
//! Options: `--seconds N` (default 60), `--sanitizer address|none` (default address),
//! `--jobs N` (libFuzzer `-jobs`/`-workers`, default 1: one process on one core), targets
//! (default all).

use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::Instant;

use crate::workspace_root;

/// Every fuzz target in `fuzz/fuzz_targets/`.
pub const TARGETS: [&str; 6] = [
    "pcd_reader",
    "ply_reader",
    "depth_rig",
    "config",
    "ros_bag",
    "las_reader",
];

struct Options {
    seconds: u64,
    sanitizer: String,
    jobs: u32,
    targets: Vec<String>,
}

fn parse_args(args: &[String]) -> Result<Options, String> {
    let mut options = Options {
        seconds: 60,
        sanitizer: "address".into(),
        jobs: 1,
        targets: Vec::new(),
    };
    let mut it = args.iter();
    while let Some(arg) = it.next() {
        let mut value = |name: &str| {
            it.next()
                .cloned()
                .ok_or_else(|| format!("fuzz: {name} needs a value"))
        };
        match arg.as_str() {
            "--seconds" => {
                let v = value("--seconds")?;
                options.seconds = v.parse().ok().filter(|&s| s > 0).ok_or_else(|| {
                    format!("fuzz: --seconds takes a positive integer, got `{v}`")
                })?;
            }
            "--sanitizer" => {
                let v = value("--sanitizer")?;
                if !matches!(v.as_str(), "address" | "none") {
                    return Err(format!(
                        "fuzz: --sanitizer takes `address` or `none`, got `{v}`"
                    ));
                }
                options.sanitizer = v;
            }
            "--jobs" => {
                let v = value("--jobs")?;
                options.jobs =
                    v.parse().ok().filter(|&j| j > 0).ok_or_else(|| {
                        format!("fuzz: --jobs takes a positive integer, got `{v}`")
                    })?;
            }
            "-h" | "--help" => return Err(USAGE.into()),
            flag if flag.starts_with('-') => {
                return Err(format!("fuzz: unknown option `{flag}`\n{USAGE}"))
            }
            target => {
                if !TARGETS.contains(&target) {
                    return Err(format!(
                        "fuzz: unknown target `{target}`; targets: {}",
                        TARGETS.join(", ")
                    ));
                }
                options.targets.push(target.to_string());
            }
        }
    }
    if options.targets.is_empty() {
        options.targets = TARGETS.iter().map(|t| t.to_string()).collect();
    }
    Ok(options)
}

const USAGE: &str =
    "usage: cargo xtask fuzz [--seconds N] [--sanitizer address|none] [--jobs N] [TARGET…]\n\
targets: pcd_reader ply_reader depth_rig config ros_bag las_reader (default: all)";

/// What one libFuzzer run reported.
struct Outcome {
    target: String,
    executions: Option<u64>,
    seconds: f64,
    crashed: bool,
    artifacts: Vec<PathBuf>,
}

/// Runs the task.
///
/// # Errors
/// Bad arguments, cargo-fuzz missing, a build failure, or a target that crashed.
pub fn run(args: &[String]) -> Result<(), String> {
    let options = parse_args(args)?;
    let root = workspace_root();
    let fuzz_dir = root.join("fuzz");
    let have_cargo_fuzz = crate::cargo()
        .args(["fuzz", "--version"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .map(|s| s.success())
        .unwrap_or(false);
    if !have_cargo_fuzz {
        return Err("fuzz: cargo-fuzz is not installed: run `cargo install cargo-fuzz`".into());
    }
    let mut outcomes = Vec::new();
    for target in &options.targets {
        outcomes.push(run_target(&root, &fuzz_dir, target, &options)?);
    }
    println!("\nfuzz summary ({} s per target):", options.seconds);
    for o in &outcomes {
        let execs = o
            .executions
            .map_or_else(|| "?".to_string(), |n| n.to_string());
        println!(
            "  {:<12} {:>12} executions in {:>6.0} s  {}",
            o.target,
            execs,
            o.seconds,
            if o.crashed { "CRASHED" } else { "no crash" }
        );
        for a in &o.artifacts {
            println!("               artifact: {}", a.display());
        }
    }
    let crashed: Vec<&str> = outcomes
        .iter()
        .filter(|o| o.crashed)
        .map(|o| o.target.as_str())
        .collect();
    if crashed.is_empty() {
        Ok(())
    } else {
        Err(format!(
            "fuzz: {} crashed; inputs under fuzz/artifacts/ (reproduce with `RUSTC_BOOTSTRAP=1 cargo fuzz run TARGET ARTIFACT`)",
            crashed.join(", ")
        ))
    }
}

fn artifacts_of(fuzz_dir: &Path, target: &str) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(fuzz_dir.join("artifacts").join(target))
        .map(|entries| {
            entries
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.is_file())
                .collect()
        })
        .unwrap_or_default();
    files.sort();
    files
}

fn run_target(
    root: &Path,
    fuzz_dir: &Path,
    target: &str,
    options: &Options,
) -> Result<Outcome, String> {
    let seeds = fuzz_dir.join("corpus").join(target);
    if !seeds.is_dir() {
        return Err(format!("fuzz: no seed corpus at {}", seeds.display()));
    }
    // New inputs go to the scratch dir (first corpus dir); the seed dir is only read.
    let scratch = fuzz_dir.join("target").join("corpus-scratch").join(target);
    std::fs::create_dir_all(&scratch).map_err(|e| format!("{}: {e}", scratch.display()))?;
    let before = artifacts_of(fuzz_dir, target);
    let log_path = fuzz_dir.join("target").join(format!("fuzz-{target}.log"));
    let log =
        std::fs::File::create(&log_path).map_err(|e| format!("{}: {e}", log_path.display()))?;
    let log_err = log
        .try_clone()
        .map_err(|e| format!("{}: {e}", log_path.display()))?;
    let mut cmd = crate::cargo();
    cmd.env("RUSTC_BOOTSTRAP", "1")
        .args(["fuzz", "run", "--sanitizer", &options.sanitizer]);
    // `laz` asserts properties of decoded symbols with `debug_assert!`, which hostile data
    // breaks; gtd's builds compile them out, so this target is fuzzed as built (`-O`: release,
    // no debug assertions), where only real panics and allocations count.
    if target == "las_reader" {
        cmd.arg("-O");
    }
    cmd.arg(target)
        .arg(&scratch)
        .arg(&seeds)
        .arg("--")
        .arg(format!("-max_total_time={}", options.seconds))
        .arg("-print_final_stats=1");
    // One job is libFuzzer's plain single-process mode (one core). `-jobs=1` would not be: any
    // `-jobs` switches to a supervisor that restarts the job and logs to fuzz-N.log.
    if options.jobs > 1 {
        cmd.arg(format!("-jobs={}", options.jobs))
            .arg(format!("-workers={}", options.jobs));
    }
    cmd.current_dir(root).stdout(log).stderr(log_err);
    eprintln!(
        "xtask: fuzzing {target} for {} s (log: {})",
        options.seconds,
        log_path.display()
    );
    let start = Instant::now();
    let status = cmd
        .status()
        .map_err(|e| format!("fuzz: cannot run cargo fuzz: {e}"))?;
    let seconds = start.elapsed().as_secs_f64();
    let text = read_logs(&log_path, fuzz_dir, options.jobs);
    let executions = executions(&text);
    let after = artifacts_of(fuzz_dir, target);
    let artifacts: Vec<PathBuf> = after.into_iter().filter(|a| !before.contains(a)).collect();
    let built = text.contains("Running:") || text.contains("INFO: Seed:");
    if !status.success() && !built {
        return Err(format!(
            "fuzz: `cargo fuzz run {target}` failed before fuzzing ({status}); see {}",
            log_path.display()
        ));
    }
    let crashed = !status.success() || !artifacts.is_empty();
    if crashed {
        print_crash_report(&text);
    }
    Ok(Outcome {
        target: target.to_string(),
        executions,
        seconds,
        crashed,
        artifacts,
    })
}

/// Prints the panic message and the top of its backtrace (or the sanitizer's report), then
/// cargo-fuzz's closing lines (failing input, how to reproduce and minimize).
fn print_crash_report(log: &str) {
    let lines: Vec<&str> = log.lines().collect();
    let start = lines
        .iter()
        .position(|l| l.contains("panicked at"))
        .or_else(|| lines.iter().position(|l| l.contains("ERROR: ")))
        .unwrap_or(lines.len().saturating_sub(40));
    let head_end = (start + 30).min(lines.len());
    // cargo-fuzz's closing block runs from "Failing input" to its own "Error:" line.
    let tail_start = lines
        .iter()
        .rposition(|l| l.contains("Failing input"))
        .unwrap_or(lines.len().saturating_sub(15))
        .max(head_end);
    let tail_end = lines
        .iter()
        .rposition(|l| l.starts_with("Error: "))
        .map_or(lines.len(), |i| i + 1)
        .max(tail_start);
    for line in lines.get(start..head_end).unwrap_or_default() {
        eprintln!("  | {line}");
    }
    if tail_start > head_end {
        eprintln!("  | …");
    }
    for line in lines.get(tail_start..tail_end).unwrap_or_default() {
        eprintln!("  | {line}");
    }
}

/// The run's log, plus libFuzzer's per-job logs (`fuzz-N.log`, written in the working
/// directory) when it ran with more than one job.
fn read_logs(log_path: &Path, fuzz_dir: &Path, jobs: u32) -> String {
    let mut text = std::fs::read_to_string(log_path).unwrap_or_default();
    if jobs > 1 {
        for job in 0..jobs {
            for dir in [fuzz_dir.to_path_buf(), workspace_root()] {
                let path = dir.join(format!("fuzz-{job}.log"));
                if let Ok(t) = std::fs::read_to_string(&path) {
                    text.push('\n');
                    text.push_str(&t);
                }
            }
        }
    }
    text
}

/// Total executions: the sum of every `stat::number_of_executed_units:` line (one per job),
/// or the last `#N` status line when no final stats were printed.
fn executions(log: &str) -> Option<u64> {
    let stats: Vec<u64> = log
        .lines()
        .filter_map(|l| l.trim().strip_prefix("stat::number_of_executed_units:"))
        .filter_map(|v| v.trim().parse().ok())
        .collect();
    if !stats.is_empty() {
        return Some(stats.iter().sum());
    }
    log.lines()
        .rev()
        .filter_map(|l| l.strip_prefix('#'))
        .filter_map(|l| l.split_whitespace().next())
        .find_map(|n| n.parse().ok())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn parses_seconds_and_targets() {
        let o = parse_args(&args(&["--seconds", "5", "config", "pcd_reader"])).unwrap();
        assert_eq!(o.seconds, 5);
        assert_eq!(o.targets, ["config", "pcd_reader"]);
        let o = parse_args(&[]).unwrap();
        assert_eq!(o.targets.len(), TARGETS.len());
        assert!(parse_args(&args(&["--seconds", "0"])).is_err());
        assert!(parse_args(&args(&["--seconds"])).is_err());
        assert!(parse_args(&args(&["nope"])).is_err());
        assert!(parse_args(&args(&["--sanitizer", "memory"])).is_err());
    }

    #[test]
    fn counts_executions() {
        let log = "#2\tINITED cov: 10\n#4096\tpulse\n#123456\tDONE   cov: 99 ft: 3\n\
                   stat::number_of_executed_units: 123457\nstat::average_exec_per_sec:   205\n";
        assert_eq!(executions(log), Some(123_457));
        assert_eq!(executions("#77\tDONE cov: 1\n"), Some(77));
        assert_eq!(executions("nothing"), None);
    }
}
