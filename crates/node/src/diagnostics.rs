//! `diagnostic_msgs/msg/DiagnosticArray`, and the node's running statistics as one.

use gtd_ros::msg::Header;
use serde::{Deserialize, Serialize};

/// ROS type name of [`DiagnosticArray`].
pub const DIAGNOSTIC_ARRAY: &str = "diagnostic_msgs/msg/DiagnosticArray";

/// `diagnostic_msgs/msg/KeyValue`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct KeyValue {
    /// The key.
    pub key: String,
    /// The value, as text.
    pub value: String,
}

/// `diagnostic_msgs/msg/DiagnosticStatus`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    /// [`DiagnosticStatus::OK`], `WARN`, `ERROR` or `STALE`.
    pub level: u8,
    /// Name of the component.
    pub name: String,
    /// Human-readable summary.
    pub message: String,
    /// Hardware identifier.
    pub hardware_id: String,
    /// The values.
    pub values: Vec<KeyValue>,
}

impl DiagnosticStatus {
    /// Level OK.
    pub const OK: u8 = 0;
    /// Level WARN.
    pub const WARN: u8 = 1;
    /// Level ERROR.
    pub const ERROR: u8 = 2;
}

/// `diagnostic_msgs/msg/DiagnosticArray`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct DiagnosticArray {
    /// Header (stamp: when published).
    pub header: Header,
    /// One status per component.
    pub status: Vec<DiagnosticStatus>,
}

/// Running counts and latencies of the node.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Stats {
    /// Input messages received.
    pub received: u64,
    /// Frames detected and published.
    pub processed: u64,
    /// Frames replaced by a newer one before the worker took them (newest frame wins).
    pub dropped: u64,
    /// Messages that did not decode (logged with their field and skipped).
    pub malformed: u64,
    /// Frames the pipeline refused (e.g. too few points).
    pub failed: u64,
    /// Receive-to-publish latency of the last processed frame, milliseconds.
    pub last_latency_ms: f64,
    /// Largest receive-to-publish latency, milliseconds.
    pub max_latency_ms: f64,
    /// Sum of the latencies (for the mean), milliseconds.
    pub sum_latency_ms: f64,
    /// Pipeline time of the last processed frame, milliseconds.
    pub last_detect_ms: f64,
}

impl Stats {
    /// Mean receive-to-publish latency, milliseconds (0 before the first frame).
    pub fn mean_latency_ms(&self) -> f64 {
        if self.processed == 0 {
            0.0
        } else {
            self.sum_latency_ms / self.processed as f64
        }
    }

    /// Records one processed frame.
    pub fn record(&mut self, latency_ms: f64, detect_ms: f64) {
        self.processed += 1;
        self.last_latency_ms = latency_ms;
        self.max_latency_ms = self.max_latency_ms.max(latency_ms);
        self.sum_latency_ms += latency_ms;
        self.last_detect_ms = detect_ms;
    }
}

/// The statistics as a one-status array named `name`: level WARN when messages were malformed
/// or refused since `previous` (the statistics of the previous report), else OK.
pub fn diagnostic_array(
    header: Header,
    name: &str,
    now: &Stats,
    previous: &Stats,
) -> DiagnosticArray {
    let new_bad = (now.malformed + now.failed) > (previous.malformed + previous.failed);
    let new_drops = now.dropped - previous.dropped.min(now.dropped);
    let kv = |key: &str, value: String| KeyValue {
        key: key.to_string(),
        value,
    };
    DiagnosticArray {
        header,
        status: vec![DiagnosticStatus {
            level: if new_bad {
                DiagnosticStatus::WARN
            } else {
                DiagnosticStatus::OK
            },
            name: name.to_string(),
            message: format!(
                "{} frames processed, {} dropped ({} since the last report), {} malformed, {} refused",
                now.processed, now.dropped, new_drops, now.malformed, now.failed
            ),
            hardware_id: String::new(),
            values: vec![
                kv("frames_received", now.received.to_string()),
                kv("frames_processed", now.processed.to_string()),
                kv("frames_dropped", now.dropped.to_string()),
                kv("messages_malformed", now.malformed.to_string()),
                kv("frames_refused", now.failed.to_string()),
                kv("latency_last_ms", format!("{:.3}", now.last_latency_ms)),
                kv("latency_mean_ms", format!("{:.3}", now.mean_latency_ms())),
                kv("latency_max_ms", format!("{:.3}", now.max_latency_ms)),
                kv("detect_last_ms", format!("{:.3}", now.last_detect_ms)),
            ],
        }],
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn cdr_layout_is_the_ros_one() {
        let a = DiagnosticArray {
            header: Header::default(),
            status: vec![DiagnosticStatus {
                level: 1,
                name: "n".into(),
                message: String::new(),
                hardware_id: String::new(),
                values: vec![KeyValue {
                    key: "k".into(),
                    value: "v".into(),
                }],
            }],
        };
        let bytes = gtd_ros::to_cdr(&a, "diag").unwrap();
        #[rustfmt::skip]
        let expected: Vec<u8> = vec![
            0, 1, 0, 0,
            0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, // stamp, frame_id ""
            1, 0, 0, 0,             // one status
            1, 0, 0, 0,             // level + padding to the string length
            2, 0, 0, 0, b'n', 0, 0, 0,
            1, 0, 0, 0, 0, 0, 0, 0,
            1, 0, 0, 0, 0, 0, 0, 0,
            1, 0, 0, 0,             // one key/value
            2, 0, 0, 0, b'k', 0, 0, 0,
            2, 0, 0, 0, b'v', 0,
        ];
        assert_eq!(bytes, expected);
        let back: DiagnosticArray = gtd_ros::from_cdr_owned(&bytes, "diag").unwrap();
        assert_eq!(back, a);
    }

    #[test]
    fn warns_only_on_new_bad_messages() {
        let mut s = Stats::default();
        s.record(10.0, 8.0);
        let a = diagnostic_array(Header::default(), "gtd", &s, &Stats::default());
        assert_eq!(a.status[0].level, DiagnosticStatus::OK);
        let mut t = s;
        t.malformed = 1;
        assert_eq!(
            diagnostic_array(Header::default(), "gtd", &t, &s).status[0].level,
            DiagnosticStatus::WARN
        );
        assert_eq!(
            diagnostic_array(Header::default(), "gtd", &t, &t).status[0].level,
            DiagnosticStatus::OK
        );
    }

    proptest! {
        /// Mean ≤ max, last is the last recorded, counts add up.
        #[test]
        fn latency_statistics_are_consistent(l in proptest::collection::vec((0.0f64..1e4, 0.0f64..1e4), 1..50)) {
            let mut s = Stats::default();
            for &(lat, det) in &l {
                s.record(lat, det);
            }
            prop_assert_eq!(s.processed, l.len() as u64);
            prop_assert!(s.mean_latency_ms() <= s.max_latency_ms + 1e-9);
            prop_assert_eq!(s.last_latency_ms, l[l.len() - 1].0);
            let max = l.iter().map(|x| x.0).fold(0.0, f64::max);
            prop_assert_eq!(s.max_latency_ms, max);
        }
    }
}
