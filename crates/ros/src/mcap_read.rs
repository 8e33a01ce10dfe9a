//! The MCAP storage of a bag (or a bare `.mcap` file).

use std::collections::BTreeMap;
use std::path::Path;

use crate::bag_message::{in_range, BagMessage, Flow, TimeRange, TopicInfo};
use crate::{mcap_check, RosError};

fn mcap_err(path: &Path, context: Option<String>, e: impl std::fmt::Display) -> RosError {
    RosError::Mcap {
        path: path.to_path_buf(),
        context,
        message: e.to_string(),
    }
}

std::thread_local! {
    // Whether this thread is inside `guarded` (see [`parser_panic_is_handled`]).
    static IN_GUARDED_PARSER: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Runs a call into the `mcap` crate, turning a panic of that parser on malformed input into
/// an error (the fuzzer found one: an integer overflow on a chunk record length in
/// `mcap` 0.26's linear reader).
fn guarded<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    let outer = IN_GUARDED_PARSER.with(|flag| flag.replace(true));
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    IN_GUARDED_PARSER.with(|flag| flag.set(outer));
    result.map_err(|_| "malformed MCAP (the MCAP parser gave up on it)".to_string())
}

/// Whether a panic on the current thread now would be caught here and returned as an error
/// naming the bag: true while `mcap` parses a file. A program's panic hook can stay quiet then
/// (the `gtd` binary does), so a malformed bag gives one clear error and no panic message.
pub fn parser_panic_is_handled() -> bool {
    IN_GUARDED_PARSER.with(std::cell::Cell::get)
}

fn read(path: &Path) -> Result<Vec<u8>, RosError> {
    crate::bag_message::check_regular_file(path)?;
    std::fs::read(path).map_err(|source| RosError::Io {
        path: path.to_path_buf(),
        source,
    })
}

fn type_of(channel: &mcap::Channel) -> String {
    channel
        .schema
        .as_ref()
        .map(|s| s.name.clone())
        .unwrap_or_default()
}

/// Topics and first log time of an MCAP file held in memory: from the summary section when it
/// has one, else from a scan of the messages (a truncated or malformed file lists what precedes
/// the cut). Only records [`mcap_check::check`] passed reach the `mcap` parser.
pub fn topics_of(path: &Path, bytes: &[u8]) -> Result<(Vec<TopicInfo>, Option<u64>), RosError> {
    let checked = mcap_check::check(bytes);
    if checked.summary_readable {
        if let Ok(Ok(Some(summary))) = guarded(|| mcap::Summary::read(bytes)) {
            if let Some(stats) = &summary.stats {
                let mut topics: BTreeMap<String, TopicInfo> = BTreeMap::new();
                for (id, ch) in &summary.channels {
                    let count = stats.channel_message_counts.get(id).copied().unwrap_or(0);
                    topics
                        .entry(ch.topic.clone())
                        .and_modify(|t| t.message_count += count)
                        .or_insert(TopicInfo {
                            name: ch.topic.clone(),
                            type_name: type_of(ch),
                            message_count: count,
                        });
                }
                let start = (stats.message_count > 0).then_some(stats.message_start_time);
                return Ok((topics.into_values().collect(), start));
            }
        }
    }
    let mut stream = mcap::MessageStream::new(&bytes[..checked.valid_len])
        .map_err(|e| mcap_err(path, None, e))?;
    let mut topics: BTreeMap<String, TopicInfo> = BTreeMap::new();
    let mut start: Option<u64> = None;
    while let Ok(Some(message)) = guarded(|| stream.next()) {
        let Ok(m) = message else { break };
        start = Some(start.map_or(m.log_time, |s| s.min(m.log_time)));
        topics
            .entry(m.channel.topic.clone())
            .and_modify(|t| t.message_count += 1)
            .or_insert(TopicInfo {
                name: m.channel.topic.clone(),
                type_name: type_of(&m.channel),
                message_count: 1,
            });
    }
    match checked.problem {
        // Nothing readable before the problem: the file is not a bag to list.
        Some(problem) if topics.is_empty() => Err(mcap_err(path, None, problem)),
        _ => Ok((topics.into_values().collect(), start)),
    }
}

pub(crate) fn topics(path: &Path) -> Result<(Vec<TopicInfo>, Option<u64>), RosError> {
    topics_of(path, &read(path)?)
}

/// Visits the messages of `topic` in an MCAP file held in memory. `index` counts the topic's
/// messages across files.
pub fn messages_of<E: From<RosError>>(
    path: &Path,
    bytes: &[u8],
    topic: &str,
    range: TimeRange,
    index: &mut u64,
    visit: &mut impl FnMut(BagMessage<'_>) -> Result<Flow, E>,
) -> Result<Flow, E> {
    let checked = mcap_check::check(bytes);
    let context = |index: u64| Some(format!("reading topic {topic} after message {index}"));
    // The first problem, reported once the whole records before it are read.
    let problem = |index: u64| {
        checked
            .problem
            .as_ref()
            .map(|p| mcap_err(path, context(index), p))
    };
    if checked.valid_len == 0 {
        if let Some(e) = problem(*index) {
            return Err(e.into());
        }
    }
    let mut stream = mcap::MessageStream::new(&bytes[..checked.valid_len])
        .map_err(|e| mcap_err(path, None, e))?;
    loop {
        let next = guarded(|| stream.next()).map_err(|e| mcap_err(path, context(*index), e))?;
        let Some(message) = next else {
            match problem(*index) {
                Some(e) => return Err(e.into()),
                None => break,
            }
        };
        let m = match message {
            Ok(m) => m,
            Err(e) => {
                // The checked prefix ends where the problem starts: `mcap` meets its end there.
                let at_cut = matches!(e, mcap::McapError::UnexpectedEof);
                return Err(match problem(*index) {
                    Some(p) if at_cut => p,
                    _ => mcap_err(path, context(*index), e),
                }
                .into());
            }
        };
        if m.channel.topic != topic {
            continue;
        }
        if m.channel.message_encoding != "cdr" {
            return Err(mcap_err(
                path,
                Some(format!("topic {topic} message {}", *index)),
                format!(
                    "message encoding `{}` is not cdr",
                    m.channel.message_encoding
                ),
            )
            .into());
        }
        let i = *index;
        *index += 1;
        if !in_range(&range, m.log_time) {
            continue;
        }
        let flow = visit(BagMessage {
            topic,
            index: i,
            log_time_ns: m.log_time,
            data: &m.data,
        })?;
        if flow == Flow::Stop {
            return Ok(Flow::Stop);
        }
    }
    Ok(Flow::Continue)
}

pub(crate) fn messages<E: From<RosError>>(
    path: &Path,
    topic: &str,
    range: TimeRange,
    index: &mut u64,
    visit: &mut impl FnMut(BagMessage<'_>) -> Result<Flow, E>,
) -> Result<Flow, E> {
    let bytes = read(path)?;
    messages_of(path, &bytes, topic, range, index, visit)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn guarded_catches_a_parser_panic_and_flags_only_inside() {
        assert!(!parser_panic_is_handled());
        assert!(matches!(guarded(parser_panic_is_handled), Ok(true)));
        let failed = guarded(|| -> u8 { panic!("slice index out of range") });
        assert!(failed.is_err_and(|e| e.contains("malformed MCAP")));
        assert!(!parser_panic_is_handled());
    }
}
