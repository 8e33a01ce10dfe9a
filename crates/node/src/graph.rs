//! Graph presence: the `rmw_dds_common/msg/ParticipantEntitiesInfo` message every `rmw`
//! participant publishes on the DDS topic `ros_discovery_info`, naming its nodes and, per node,
//! the GUIDs of the node's DataReaders and DataWriters. `ros2 node list`, `ros2 node info` and
//! `rqt_graph` build the ROS graph from it (the DDS discovery data alone has no node names).
//!
//! A GID is the 16-byte RTPS GUID (prefix, entity key, entity kind), as `rmw_cyclonedds_cpp` and
//! `rmw_fastrtps_cpp` fill it; its message layout differs by distribution: Humble's
//! `rmw_dds_common/msg/Gid` is `char[24] data` (the GUID, then 8 zero bytes), Iron's and
//! Jazzy's `uint8[16] data`. A subscriber decodes only the layout of its own distribution, so
//! the node writes the one of [`RosDistro`].
//!
//! ```rust
//! use gtd_node::graph::{Gid, NodeEntitiesInfo, ParticipantEntitiesInfo};
//! use gtd_ros::RosDistro;
//!
//! let guid = [1u8; 16];
//! let info = ParticipantEntitiesInfo {
//!     gid: Gid::new(guid, RosDistro::Jazzy),
//!     node_entities_info_seq: vec![NodeEntitiesInfo {
//!         node_namespace: "/".into(),
//!         node_name: "gtd".into(),
//!         reader_gid_seq: vec![],
//!         writer_gid_seq: vec![Gid::new([2; 16], RosDistro::Jazzy)],
//!     }],
//! };
//! let cdr = gtd_ros::to_cdr(&info, "ros_discovery_info")?;
//! // 4-byte encapsulation, the 16-byte gid, one node: "/" and "gtd", no readers, one writer.
//! assert_eq!(cdr.len(), 4 + 16 + 4 + (4 + 2 + 2) + (4 + 4) + 4 + 4 + 16);
//! let humble = Gid::new(guid, RosDistro::Humble);
//! assert_eq!(gtd_ros::to_cdr(&humble, "gid")?.len(), 4 + 24);
//! # Ok::<(), gtd_ros::RosError>(())
//! ```

use gtd_ros::RosDistro;
use serde::ser::SerializeTuple;
use serde::{Serialize, Serializer};

/// The DDS topic of the graph information (no `rt/` prefix: it is not a ROS topic).
pub const ROS_DISCOVERY_INFO: &str = "ros_discovery_info";

/// The ROS type of [`ParticipantEntitiesInfo`].
pub const PARTICIPANT_ENTITIES_INFO: &str = "rmw_dds_common/msg/ParticipantEntitiesInfo";

/// `rmw_dds_common/msg/Gid`: an RTPS GUID in the distribution's layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Gid {
    /// The RTPS GUID: 12-byte prefix, 3-byte entity key, entity kind.
    pub guid: [u8; 16],
    /// Whose layout is written (Humble: 24 bytes, Jazzy: 16).
    pub distro: RosDistro,
}

impl Gid {
    /// The GID of `guid` in `distro`'s layout.
    pub fn new(guid: [u8; 16], distro: RosDistro) -> Gid {
        Gid { guid, distro }
    }

    /// The size of the `data` array in `distro` (`char[24]` in Humble, `uint8[16]` since Iron).
    pub fn size(distro: RosDistro) -> usize {
        match distro {
            RosDistro::Humble => 24,
            RosDistro::Jazzy => 16,
        }
    }
}

impl Serialize for Gid {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        // A fixed-size array: its bytes, no length (CDR), the GUID then zero padding.
        let n = Gid::size(self.distro);
        let mut t = s.serialize_tuple(n)?;
        for i in 0..n {
            t.serialize_element(&self.guid.get(i).copied().unwrap_or(0))?;
        }
        t.end()
    }
}

/// `rmw_dds_common/msg/NodeEntitiesInfo`: one node and its endpoints.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct NodeEntitiesInfo {
    /// Namespace (`/` or `/a/b`).
    pub node_namespace: String,
    /// Node name.
    pub node_name: String,
    /// GIDs of the node's DataReaders (subscriptions and service request readers).
    pub reader_gid_seq: Vec<Gid>,
    /// GIDs of the node's DataWriters (publishers and service reply writers).
    pub writer_gid_seq: Vec<Gid>,
}

/// `rmw_dds_common/msg/ParticipantEntitiesInfo`: a participant and its nodes.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ParticipantEntitiesInfo {
    /// The participant's GID (its GUID, entity id `0x000001c1`).
    pub gid: Gid,
    /// Its nodes (gtd: one).
    pub node_entities_info_seq: Vec<NodeEntitiesInfo>,
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    fn guid(b: u8) -> [u8; 16] {
        std::array::from_fn(|i| b.wrapping_add(i as u8))
    }

    #[test]
    fn layout_is_the_idl_one() {
        for distro in [RosDistro::Humble, RosDistro::Jazzy] {
            let n = Gid::size(distro);
            let info = ParticipantEntitiesInfo {
                gid: Gid::new(guid(0x10), distro),
                node_entities_info_seq: vec![NodeEntitiesInfo {
                    node_namespace: "/r".into(),
                    node_name: "gtd".into(),
                    reader_gid_seq: vec![Gid::new(guid(0x40), distro)],
                    writer_gid_seq: vec![
                        Gid::new(guid(0x50), distro),
                        Gid::new(guid(0x60), distro),
                    ],
                }],
            };
            let cdr = gtd_ros::to_cdr(&info, "info").unwrap();
            let body = &cdr[4..];
            let mut want = guid(0x10).to_vec();
            want.resize(n, 0);
            want.extend_from_slice(&1u32.to_le_bytes());
            // Strings: length with the NUL, bytes, NUL; 4-aligned before each length.
            want.extend_from_slice(&3u32.to_le_bytes());
            want.extend_from_slice(b"/r\0");
            want.push(0);
            want.extend_from_slice(&4u32.to_le_bytes());
            want.extend_from_slice(b"gtd\0");
            for seq in [&[0x40u8][..], &[0x50, 0x60]] {
                want.extend_from_slice(&(seq.len() as u32).to_le_bytes());
                for &b in seq {
                    let mut g = guid(b).to_vec();
                    g.resize(n, 0);
                    want.extend_from_slice(&g);
                }
            }
            assert_eq!(body, &want[..], "{distro:?}");
        }
    }
}
