//! The node: a DDS participant, the input reader, the output writers, and the loop that feeds
//! the detection worker through a newest-wins [`Slot`].

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, PoisonError};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use glam::DVec3;
use gtd_pipeline::Pipeline;
use gtd_ros::msg::{type_name, Header, Time};
use gtd_ros::{MarkerStyle, RosDistro};
use rustdds::mio1::{Events, Interest, Poll, Token};
use rustdds::no_key::{DataReader, DataWriter};
use rustdds::policy::{Durability, History, Reliability};
use rustdds::{
    DomainParticipant, DomainParticipantBuilder, QosPolicies, QosPolicyBuilder, RTPSEntity,
    TopicKind, WriteOptionsBuilder,
};
use serde::Serialize;

use crate::diagnostics::{diagnostic_array, Stats, DIAGNOSTIC_ARRAY};
use crate::graph::{
    Gid, NodeEntitiesInfo, ParticipantEntitiesInfo, PARTICIPANT_ENTITIES_INFO, ROS_DISCOVERY_INFO,
};
use crate::mapping::{decode_cloud, frame_outputs, TERRAIN_FRAME_ID};
use crate::names::{dds_topic, dds_type_name, expand_topic};
use crate::params::{
    ListParametersRequest, NamesRequest, Parameter, ParameterEvent, Parameters,
    SetParametersRequest, SetParametersResult, MAX_REQUEST_ITEMS,
};
use crate::raw::{CdrPayload, RawCdr};
use crate::slot::{Slot, Take};
use crate::NodeError;

/// Settings of the node (the detection parameters are the [`Pipeline`]'s).
#[derive(Debug, Clone, PartialEq)]
pub struct NodeOptions {
    /// Node name (`~` in topic names).
    pub name: String,
    /// Namespace, `/` or absolute.
    pub namespace: String,
    /// DDS domain (`ROS_DOMAIN_ID`, see [`domain_id_from_env`]).
    pub domain_id: u16,
    /// Input topic (sensor_msgs/PointCloud2).
    pub input: String,
    /// Subscribe reliably instead of with the sensor-data QoS (best effort, keep last 5).
    pub reliable: bool,
    /// Child frame of the published transform.
    pub terrain_frame: String,
    /// Period of the diagnostics.
    pub diagnostics_period: Duration,
    /// Marker sizes.
    pub marker_style: MarkerStyle,
    /// Advertise and use the loopback interface only (same-host peers, e.g. tests).
    pub loopback_only: bool,
    /// The distribution whose `rmw_dds_common` layout `ros_discovery_info` is written in.
    pub ros_distro: RosDistro,
}

impl Default for NodeOptions {
    fn default() -> Self {
        NodeOptions {
            name: "gtd".into(),
            namespace: "/".into(),
            domain_id: 0,
            input: "/points".into(),
            reliable: false,
            terrain_frame: TERRAIN_FRAME_ID.into(),
            diagnostics_period: Duration::from_secs(1),
            marker_style: MarkerStyle::default(),
            loopback_only: false,
            ros_distro: RosDistro::Jazzy,
        }
    }
}

/// Largest domain id whose RTPS ports fit in 16 bits (7400 + 250·d + 11 ≤ 65535).
pub const MAX_DOMAIN_ID: u16 = 232;

/// The domain of `ROS_DOMAIN_ID`'s value (unset or empty: 0, as ROS 2).
pub fn domain_id_from_env(value: Option<&str>) -> Result<u16, NodeError> {
    let v = match value.map(str::trim) {
        None | Some("") => return Ok(0),
        Some(v) => v,
    };
    let err = |message: String| NodeError::Domain {
        value: v.to_string(),
        message,
    };
    let d: u16 = v
        .parse()
        .map_err(|_| err("not a non-negative integer".into()))?;
    if d > MAX_DOMAIN_ID {
        return Err(err(format!(
            "above {MAX_DOMAIN_ID} (the RTPS ports would not fit)"
        )));
    }
    Ok(d)
}

/// The fully qualified ROS names of the node's topics.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Topics {
    /// Input PointCloud2.
    pub input: String,
    /// Graspability map PointCloud2.
    pub map: String,
    /// Target MarkerArray.
    pub targets: String,
    /// Target PoseArray.
    pub poses: String,
    /// TFMessage.
    pub tf: String,
    /// DiagnosticArray.
    pub diagnostics: String,
    /// rcl_interfaces/ParameterEvent.
    pub parameter_events: String,
}

impl Topics {
    /// The topics of a node with `options`.
    pub fn new(o: &NodeOptions) -> Result<Topics, NodeError> {
        let e = |n: &str| expand_topic(n, &o.name, &o.namespace);
        Ok(Topics {
            input: e(&o.input)?,
            map: e("~/graspability_map")?,
            targets: e("~/targets")?,
            poses: e("~/target_poses")?,
            tf: e("/tf")?,
            diagnostics: e("/diagnostics")?,
            parameter_events: e("/parameter_events")?,
        })
    }
}

/// What happened, for the caller to log.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// A frame was detected and its outputs published.
    Frame {
        /// Input header (copied to every output).
        header: Header,
        /// Finite points of the input.
        points: usize,
        /// Targets found.
        targets: usize,
        /// Pipeline time, milliseconds.
        detect_ms: f64,
        /// Receive-to-publish latency, milliseconds.
        latency_ms: f64,
    },
    /// A frame was replaced by a newer one before the worker took it.
    Dropped {
        /// Header of the dropped frame.
        header: Header,
    },
    /// A message did not decode; it was skipped.
    Malformed {
        /// The error, naming the message and field.
        error: String,
    },
    /// The pipeline refused a frame, or publishing failed.
    Failed {
        /// Header of the frame.
        header: Header,
        /// The error.
        error: String,
    },
    /// The diagnostics were published.
    Diagnostics(Stats),
}

struct Frame {
    header: Header,
    points: Vec<DVec3>,
    received: Instant,
}

/// A running ROS 2 participant with its reader and writers.
pub struct Node {
    options: NodeOptions,
    topics: Topics,
    participant: DomainParticipant,
    reader: DataReader<CdrPayload, RawCdr>,
    outputs: Writers,
    diagnostics: DataWriter<CdrPayload, RawCdr>,
    discovery: DataWriter<CdrPayload, RawCdr>,
    graph: ParticipantEntitiesInfo,
    services: Vec<Service>,
    events: DataWriter<CdrPayload, RawCdr>,
}

/// The ROS type of `/parameter_events`.
const PARAMETER_EVENT: &str = "rcl_interfaces/msg/ParameterEvent";

/// The parameter services (rcl_interfaces/srv/...), in [`SERVICES`]' order.
const SERVICES: [(&str, &str); 6] = [
    ("list_parameters", "ListParameters"),
    ("get_parameters", "GetParameters"),
    ("get_parameter_types", "GetParameterTypes"),
    ("set_parameters", "SetParameters"),
    ("describe_parameters", "DescribeParameters"),
    ("set_parameters_atomically", "SetParametersAtomically"),
];

/// One service: its request reader and reply writer.
struct Service {
    index: usize,
    name: String,
    requests: DataReader<CdrPayload, RawCdr>,
    replies: DataWriter<CdrPayload, RawCdr>,
}

/// rmw_cyclonedds_cpp's request header, ahead of the request and repeated in the reply.
#[derive(Debug, Clone, Copy, Serialize, serde::Deserialize)]
struct RequestHeader {
    /// The last 8 bytes of the client's GUID.
    client: [u8; 8],
    /// The client's sequence number.
    seq: i64,
}

#[derive(serde::Deserialize)]
struct CycloneRequest<T> {
    header: RequestHeader,
    body: T,
}

/// A decoded request; `header` is rmw_cyclonedds_cpp's (none from rmw_fastrtps_cpp).
struct Request<T> {
    header: Option<RequestHeader>,
    body: T,
}

#[derive(Serialize)]
struct Reply<T> {
    header: RequestHeader,
    body: T,
}

struct Writers {
    map: DataWriter<CdrPayload, RawCdr>,
    targets: DataWriter<CdrPayload, RawCdr>,
    poses: DataWriter<CdrPayload, RawCdr>,
    tf: DataWriter<CdrPayload, RawCdr>,
}

fn dds_err(entity: String) -> impl FnOnce(rustdds::dds::CreateError) -> NodeError {
    move |e| NodeError::Dds {
        entity,
        message: e.to_string(),
    }
}

fn reliable_qos(depth: i32) -> QosPolicies {
    QosPolicyBuilder::new()
        .reliability(Reliability::Reliable {
            max_blocking_time: rustdds::Duration::from_millis(100),
        })
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth })
        .build()
}

/// The `ros_discovery_info` writer, with rmw's QoS: reliable, transient local, keep last 1,
/// so that a participant joining later gets the current graph.
fn discovery_writer(p: &DomainParticipant) -> Result<DataWriter<CdrPayload, RawCdr>, NodeError> {
    let qos = QosPolicyBuilder::new()
        .reliability(Reliability::Reliable {
            max_blocking_time: rustdds::Duration::from_millis(100),
        })
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 })
        .build();
    let topic = p
        .create_topic(
            ROS_DISCOVERY_INFO.to_string(),
            dds_type_name(PARTICIPANT_ENTITIES_INFO)?,
            &qos,
            TopicKind::NoKey,
        )
        .map_err(dds_err(format!("topic `{ROS_DISCOVERY_INFO}`")))?;
    p.create_publisher(&qos)
        .map_err(dds_err(format!("the publisher of `{ROS_DISCOVERY_INFO}`")))?
        .create_datawriter_no_key::<CdrPayload, RawCdr>(&topic, Some(qos.clone()))
        .map_err(dds_err(format!("the writer of `{ROS_DISCOVERY_INFO}`")))
}

/// The sensor-data QoS of ROS 2 (`rmw_qos_profile_sensor_data`): best effort, keep last 5.
fn sensor_qos() -> QosPolicies {
    QosPolicyBuilder::new()
        .reliability(Reliability::BestEffort)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 5 })
        .build()
}

impl Node {
    /// Joins the domain and creates the reader and writers.
    pub fn new(options: NodeOptions) -> Result<Node, NodeError> {
        let topics = Topics::new(&options)?;
        let mut builder = DomainParticipantBuilder::new(options.domain_id);
        if options.loopback_only {
            builder = builder.with_only_networks([std::net::Ipv4Addr::LOCALHOST]);
        }
        let participant = builder.build().map_err(|e| NodeError::Dds {
            entity: format!("the participant on domain {}", options.domain_id),
            message: e.to_string(),
        })?;
        let topic = |name: &str, ros_type: &str, qos: &QosPolicies| {
            let dds_name = dds_topic(name);
            participant
                .create_topic(
                    dds_name.clone(),
                    dds_type_name(ros_type)?,
                    qos,
                    TopicKind::NoKey,
                )
                .map_err(dds_err(format!("topic `{dds_name}`")))
        };
        let in_qos = if options.reliable {
            reliable_qos(5)
        } else {
            sensor_qos()
        };
        let in_topic = topic(&topics.input, type_name::POINT_CLOUD2, &in_qos)?;
        let subscriber = participant
            .create_subscriber(&in_qos)
            .map_err(dds_err("the subscriber".into()))?;
        let reader = subscriber
            .create_datareader_no_key::<CdrPayload, RawCdr>(&in_topic, Some(in_qos.clone()))
            .map_err(dds_err(format!(
                "the reader of `{}`",
                dds_topic(&topics.input)
            )))?;
        let out_qos = reliable_qos(10);
        let publisher = participant
            .create_publisher(&out_qos)
            .map_err(dds_err("the publisher".into()))?;
        let writer = |name: &str, ros_type: &str| {
            let t = topic(name, ros_type, &out_qos)?;
            publisher
                .create_datawriter_no_key::<CdrPayload, RawCdr>(&t, Some(out_qos.clone()))
                .map_err(dds_err(format!("the writer of `{}`", dds_topic(name))))
        };
        let outputs = Writers {
            map: writer(&topics.map, type_name::POINT_CLOUD2)?,
            targets: writer(&topics.targets, type_name::MARKER_ARRAY)?,
            poses: writer(&topics.poses, type_name::POSE_ARRAY)?,
            tf: writer(&topics.tf, type_name::TF_MESSAGE)?,
        };
        let diagnostics = writer(&topics.diagnostics, DIAGNOSTIC_ARRAY)?;
        // rmw_qos_profile_parameter_events: reliable, volatile, keep last 1000.
        let events_qos = reliable_qos(1000);
        let events = publisher
            .create_datawriter_no_key::<CdrPayload, RawCdr>(
                &topic(&topics.parameter_events, PARAMETER_EVENT, &events_qos)?,
                Some(events_qos.clone()),
            )
            .map_err(dds_err(format!(
                "the writer of `{}`",
                dds_topic(&topics.parameter_events)
            )))?;
        let node_fqn = expand_topic("~", &options.name, &options.namespace)?;
        let srv_qos = reliable_qos(10);
        let mut services = Vec::new();
        for (index, (service, ty)) in SERVICES.iter().enumerate() {
            let rq = format!("rq{node_fqn}/{service}Request");
            let rr = format!("rr{node_fqn}/{service}Reply");
            let make_topic = |name: &str, suffix: &str| {
                participant
                    .create_topic(
                        name.to_string(),
                        format!("rcl_interfaces::srv::dds_::{ty}_{suffix}_"),
                        &srv_qos,
                        TopicKind::NoKey,
                    )
                    .map_err(dds_err(format!("topic `{name}`")))
            };
            let requests = subscriber
                .create_datareader_no_key::<CdrPayload, RawCdr>(
                    &make_topic(&rq, "Request")?,
                    Some(srv_qos.clone()),
                )
                .map_err(dds_err(format!("the reader of `{rq}`")))?;
            let replies = publisher
                .create_datawriter_no_key::<CdrPayload, RawCdr>(
                    &make_topic(&rr, "Response")?,
                    Some(srv_qos.clone()),
                )
                .map_err(dds_err(format!("the writer of `{rr}`")))?;
            services.push(Service {
                index,
                name: format!("{node_fqn}/{service}"),
                requests,
                replies,
            });
        }
        let gid = |guid: rustdds::GUID| Gid::new(guid.to_bytes(), options.ros_distro);
        let graph = ParticipantEntitiesInfo {
            gid: gid(participant.guid()),
            node_entities_info_seq: vec![NodeEntitiesInfo {
                node_namespace: options.namespace.clone(),
                node_name: options.name.clone(),
                reader_gid_seq: std::iter::once(gid(reader.guid()))
                    .chain(services.iter().map(|s| gid(s.requests.guid())))
                    .collect(),
                writer_gid_seq: [
                    &outputs.map,
                    &outputs.targets,
                    &outputs.poses,
                    &outputs.tf,
                    &diagnostics,
                    &events,
                ]
                .into_iter()
                .chain(services.iter().map(|s| &s.replies))
                .map(|w| gid(w.guid()))
                .collect(),
            }],
        };
        let discovery = discovery_writer(&participant)?;
        publish(&discovery, &graph, ROS_DISCOVERY_INFO).map_err(|message| NodeError::Dds {
            entity: format!("the first sample of `{ROS_DISCOVERY_INFO}`"),
            message,
        })?;
        Ok(Node {
            options,
            topics,
            participant,
            reader,
            outputs,
            diagnostics,
            discovery,
            graph,
            services,
            events,
        })
    }

    /// What the node announces on `ros_discovery_info`: the participant, the node, its
    /// readers and writers.
    pub fn graph(&self) -> &ParticipantEntitiesInfo {
        &self.graph
    }

    /// The node's topics.
    pub fn topics(&self) -> &Topics {
        &self.topics
    }

    /// The DDS domain joined.
    pub fn domain_id(&self) -> u16 {
        self.participant.domain_id()
    }

    /// Runs until `stop` is set: frames from the input go through `pipeline` on a worker
    /// thread (the newest waiting frame wins), results and diagnostics are published, and
    /// `log` hears of every frame, drop and bad message. Returns the final statistics.
    pub fn run<L>(self, pipeline: Pipeline, stop: &AtomicBool, log: L) -> Result<Stats, NodeError>
    where
        L: Fn(&Event) + Send + Sync,
    {
        let Node {
            options,
            topics,
            participant,
            mut reader,
            outputs,
            diagnostics,
            discovery,
            graph,
            mut services,
            events,
        } = self;
        let params = Mutex::new(Parameters::new(pipeline.config().clone()));
        let node_fqn = expand_topic("~", &options.name, &options.namespace)?;
        // The parameters are declared: announced as new, as rclcpp does on declaration.
        let declared = ParameterEvent {
            stamp: wall_clock(),
            node: node_fqn.clone(),
            new_parameters: lock(&params).all(),
            ..Default::default()
        };
        if let Err(error) = publish(&events, &declared, &topics.parameter_events) {
            log(&Event::Failed {
                header: Header::default(),
                error,
            });
        }
        let announce = |changed: Vec<Parameter>| {
            let event = ParameterEvent {
                stamp: wall_clock(),
                node: node_fqn.clone(),
                changed_parameters: changed,
                ..Default::default()
            };
            if let Err(error) = publish(&events, &event, &topics.parameter_events) {
                log(&Event::Failed {
                    header: Header::default(),
                    error,
                });
            }
        };
        let pending: Mutex<Option<Pipeline>> = Mutex::new(None);
        let stats = Mutex::new(Stats::default());
        let slot: Slot<Frame> = Slot::new();
        let input_name = dds_topic(&topics.input);
        let poll_err = |source| NodeError::Poll {
            topic: input_name.clone(),
            source,
        };
        let mut poll = Poll::new().map_err(poll_err)?;
        poll.registry()
            .register(&mut reader, Token(0), Interest::READABLE)
            .map_err(poll_err)?;
        for (i, s) in services.iter_mut().enumerate() {
            poll.registry()
                .register(&mut s.requests, Token(1 + i), Interest::READABLE)
                .map_err(poll_err)?;
        }
        let result = std::thread::scope(|scope| {
            let worker = std::thread::Builder::new()
                .name("gtd-detect".into())
                .spawn_scoped(scope, || {
                    worker_loop(pipeline, &pending, &outputs, &options, &slot, &stats, &log)
                })
                .map_err(|e| NodeError::Worker(e.to_string()))?;
            let mut events = Events::with_capacity(8);
            let mut next_report = Instant::now() + options.diagnostics_period;
            let mut reported = Stats::default();
            let mut index: u64 = 0;
            let outcome = loop {
                if stop.load(Ordering::SeqCst) || worker.is_finished() {
                    break Ok(());
                }
                let wait = next_report
                    .saturating_duration_since(Instant::now())
                    .min(Duration::from_millis(50));
                if let Err(e) = poll.poll(&mut events, Some(wait)) {
                    if e.kind() != std::io::ErrorKind::Interrupted {
                        break Err(poll_err(e));
                    }
                }
                loop {
                    let sample = match reader.take_next_sample() {
                        Ok(Some(s)) => s.into_value(),
                        Ok(None) => break,
                        Err(e) => {
                            lock(&stats).malformed += 1;
                            log(&Event::Malformed {
                                error: format!("{input_name}: {e}"),
                            });
                            continue;
                        }
                    };
                    let received = Instant::now();
                    let what = format!("{} message {index}", topics.input);
                    index += 1;
                    lock(&stats).received += 1;
                    match decode_cloud(&sample.0, &what) {
                        Ok(cloud) => {
                            let frame = Frame {
                                header: cloud.header,
                                points: cloud.points,
                                received,
                            };
                            if let Some(old) = slot.put(frame) {
                                lock(&stats).dropped += 1;
                                log(&Event::Dropped { header: old.header });
                            }
                        }
                        Err(e) => {
                            lock(&stats).malformed += 1;
                            log(&Event::Malformed {
                                error: e.to_string(),
                            });
                        }
                    }
                }
                for s in &mut services {
                    serve(s, &params, &pending, &announce, &log);
                }
                if Instant::now() >= next_report {
                    next_report += options.diagnostics_period;
                    let now = *lock(&stats);
                    let header = Header {
                        stamp: wall_clock(),
                        frame_id: String::new(),
                    };
                    let msg = diagnostic_array(header, &options.name, &now, &reported);
                    reported = now;
                    if let Err(e) = publish(&diagnostics, &msg, &topics.diagnostics) {
                        log(&Event::Failed {
                            header: Header::default(),
                            error: e,
                        });
                    }
                    log(&Event::Diagnostics(now));
                }
            };
            // Let the worker finish the frame it holds and the one waiting, then stop.
            slot.close();
            let joined = worker
                .join()
                .map_err(|_| NodeError::Worker("the detection thread panicked".into()));
            outcome.and(joined)
        });
        // The node is gone: the participant announces no node (as rmw on node destruction)
        // for the peers that outlive the participant's own lease.
        let gone = ParticipantEntitiesInfo {
            node_entities_info_seq: Vec::new(),
            ..graph
        };
        if let Err(error) = publish(&discovery, &gone, ROS_DISCOVERY_INFO) {
            log(&Event::Failed {
                header: Header::default(),
                error,
            });
        }
        drop(participant);
        result.map(|()| *lock(&stats))
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

/// The wall clock as a ROS time (the diagnostics stamp).
fn wall_clock() -> Time {
    let d = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap_or_default();
    Time {
        sec: i32::try_from(d.as_secs()).unwrap_or(i32::MAX),
        nanosec: d.subsec_nanos(),
    }
}

fn publish<T: Serialize>(
    w: &DataWriter<CdrPayload, RawCdr>,
    msg: &T,
    topic: &str,
) -> Result<(), String> {
    let payload = gtd_ros::to_cdr(msg, topic).map_err(|e| e.to_string())?;
    // ROS topics are absolute names under `rt/`; DDS-only topics (`ros_discovery_info`) as is.
    let shown = if topic.starts_with('/') {
        dds_topic(topic)
    } else {
        topic.to_string()
    };
    w.write(CdrPayload(payload), None)
        .map_err(|e| format!("publishing on {shown}: {e}"))
}

/// Answers the requests waiting on service `s`.
fn serve<L, A>(
    s: &mut Service,
    params: &Mutex<Parameters>,
    pending: &Mutex<Option<Pipeline>>,
    announce: &A,
    log: &L,
) where
    L: Fn(&Event),
    A: Fn(Vec<Parameter>),
{
    loop {
        let (sample, fast) = match s.requests.take_next_sample() {
            // A related sample identity on a request is rmw_fastrtps_cpp's convention (its
            // client puts its reply reader's GUID there): no header in the payload, the reply
            // names the request's identity in its inline QoS instead.
            Ok(Some(x)) => {
                let info = x.sample_info();
                let fast = info
                    .related_sample_identity()
                    .map(|_| info.sample_identity());
                (x.into_value(), fast)
            }
            Ok(None) => return,
            Err(e) => {
                log(&Event::Malformed {
                    error: format!("{} request: {e}", s.name),
                });
                continue;
            }
        };
        let what = format!("{} request", s.name);
        let reply = match s.index {
            0 => decode::<ListParametersRequest>(&sample.0, fast.is_some(), &what).and_then(|r| {
                let list = lock(params).list(&r.body);
                encode(r.header, &list, &what)
            }),
            1 => decode::<NamesRequest>(&sample.0, fast.is_some(), &what).and_then(|r| {
                let values = lock(params).get(&r.body.names);
                encode(r.header, &values, &what)
            }),
            2 => decode::<NamesRequest>(&sample.0, fast.is_some(), &what).and_then(|r| {
                let types = lock(params).types(&r.body.names);
                encode(r.header, &types, &what)
            }),
            3 => decode::<SetParametersRequest>(&sample.0, fast.is_some(), &what).and_then(|r| {
                let results = set_parameters(&r.body, params, pending);
                let changed: Vec<Parameter> = r
                    .body
                    .parameters
                    .iter()
                    .zip(&results)
                    .filter(|(_, ok)| ok.successful)
                    .map(|(p, _)| p.clone())
                    .collect();
                if !changed.is_empty() {
                    announce(changed);
                }
                encode(r.header, &results, &what)
            }),
            4 => decode::<NamesRequest>(&sample.0, fast.is_some(), &what).and_then(|r| {
                let descriptors = lock(params).describe(&r.body.names);
                encode(r.header, &descriptors, &what)
            }),
            _ => decode::<SetParametersRequest>(&sample.0, fast.is_some(), &what).and_then(|r| {
                let result = {
                    let mut current = lock(params);
                    let outcome = current.with_all(&r.body.parameters);
                    apply_change(outcome, &mut current, pending)
                };
                if result.successful {
                    announce(r.body.parameters.clone());
                }
                encode(r.header, &result, &what)
            }),
        };
        let sent = reply.and_then(|payload| {
            let options = WriteOptionsBuilder::new()
                .related_sample_identity_opt(fast)
                .build();
            s.replies
                .write_with_options(CdrPayload(payload), options)
                .map(|_| ())
                .map_err(|e| format!("replying on {}: {e}", s.name))
        });
        if let Err(error) = sent {
            log(&Event::Malformed { error });
        }
    }
}

/// A request: with rmw_cyclonedds_cpp's header ahead of the body, or (`fast`, rmw_fastrtps_cpp)
/// the body alone.
fn decode<T: serde::de::DeserializeOwned>(
    payload: &[u8],
    fast: bool,
    what: &str,
) -> Result<Request<T>, String> {
    if fast {
        let body = gtd_ros::from_cdr_owned(payload, what).map_err(|e| e.to_string())?;
        return Ok(Request { header: None, body });
    }
    let r: CycloneRequest<T> = gtd_ros::from_cdr_owned(payload, what).map_err(|e| e.to_string())?;
    Ok(Request {
        header: Some(r.header),
        body: r.body,
    })
}

/// A reply: the request's header (if it had one) then the body.
fn encode<T: Serialize>(
    header: Option<RequestHeader>,
    body: &T,
    what: &str,
) -> Result<Vec<u8>, String> {
    match header {
        Some(header) => gtd_ros::to_cdr(&Reply { header, body }, what),
        None => gtd_ros::to_cdr(body, what),
    }
    .map_err(|e| e.to_string())
}

/// `set_parameters`: each parameter validated and applied on its own, in order; an accepted
/// one replaces the pipeline the worker takes before its next frame.
fn set_parameters(
    req: &SetParametersRequest,
    params: &Mutex<Parameters>,
    pending: &Mutex<Option<Pipeline>>,
) -> Vec<SetParametersResult> {
    req.parameters
        .iter()
        .enumerate()
        .map(|(i, p)| {
            if i >= MAX_REQUEST_ITEMS {
                return SetParametersResult {
                    successful: false,
                    reason: format!("more than {MAX_REQUEST_ITEMS} parameters in one request"),
                };
            }
            let mut current = lock(params);
            let outcome = current.with(p);
            apply_change(outcome, &mut current, pending)
        })
        .collect()
}

/// Applies a validated change — the new parameters, and the pipeline the worker takes before
/// its next frame — or reports why it was refused (nothing changes then).
fn apply_change(
    outcome: Result<(Parameters, Pipeline), String>,
    current: &mut Parameters,
    pending: &Mutex<Option<Pipeline>>,
) -> SetParametersResult {
    match outcome {
        Ok((next, pipeline)) => {
            *current = next;
            *lock(pending) = Some(pipeline);
            SetParametersResult {
                successful: true,
                reason: String::new(),
            }
        }
        Err(reason) => SetParametersResult {
            successful: false,
            reason,
        },
    }
}

fn worker_loop<L>(
    mut pipeline: Pipeline,
    pending: &Mutex<Option<Pipeline>>,
    w: &Writers,
    options: &NodeOptions,
    slot: &Slot<Frame>,
    stats: &Mutex<Stats>,
    log: &L,
) where
    L: Fn(&Event) + Send + Sync,
{
    let topics = Topics::new(options);
    loop {
        let frame = match slot.take(Duration::from_millis(200)) {
            Take::Item(f) => f,
            Take::Empty => continue,
            Take::Closed => return,
        };
        if let Some(p) = pending
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .take()
        {
            pipeline = p;
        }
        let start = Instant::now();
        let detection = match pipeline.run(&frame.points) {
            Ok(d) => d,
            Err(e) => {
                lock(stats).failed += 1;
                log(&Event::Failed {
                    header: frame.header,
                    error: e.to_string(),
                });
                continue;
            }
        };
        let detect_ms = start.elapsed().as_secs_f64() * 1e3;
        let out = frame_outputs(
            &frame.header,
            &detection,
            &options.terrain_frame,
            options.marker_style,
        );
        let published = match &topics {
            Ok(t) => publish(&w.map, &out.map, &t.map)
                .and_then(|()| publish(&w.targets, &out.markers, &t.targets))
                .and_then(|()| publish(&w.poses, &out.poses, &t.poses))
                .and_then(|()| publish(&w.tf, &out.tf, &t.tf)),
            Err(e) => Err(e.to_string()),
        };
        if let Err(error) = published {
            lock(stats).failed += 1;
            log(&Event::Failed {
                header: frame.header,
                error,
            });
            continue;
        }
        let latency_ms = frame.received.elapsed().as_secs_f64() * 1e3;
        lock(stats).record(latency_ms, detect_ms);
        log(&Event::Frame {
            header: frame.header,
            points: frame.points.len(),
            targets: detection.targets.len(),
            detect_ms,
            latency_ms,
        });
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn default_topics_are_the_issue_ones() {
        let t = Topics::new(&NodeOptions::default()).unwrap();
        assert_eq!(t.input, "/points");
        assert_eq!(t.map, "/gtd/graspability_map");
        assert_eq!(t.targets, "/gtd/targets");
        assert_eq!(t.poses, "/gtd/target_poses");
        assert_eq!(t.tf, "/tf");
        assert_eq!(t.diagnostics, "/diagnostics");
    }

    #[test]
    fn domain_id_follows_ros() {
        assert_eq!(domain_id_from_env(None).unwrap(), 0);
        assert_eq!(domain_id_from_env(Some("")).unwrap(), 0);
        assert_eq!(domain_id_from_env(Some(" 42 ")).unwrap(), 42);
        for bad in ["-1", "x", "233", "70000"] {
            let e = domain_id_from_env(Some(bad)).unwrap_err().to_string();
            assert!(e.contains("ROS_DOMAIN_ID") && e.contains(bad), "{e}");
        }
    }

    /// rmw_cyclonedds_cpp's framing: 8 client bytes and the sequence number ahead of the
    /// request, echoed ahead of the reply; a truncated or lying request is an error.
    #[test]
    fn requests_and_replies_carry_the_cyclone_header() {
        let mut req = vec![0, 1, 0, 0];
        req.extend_from_slice(&[1, 2, 3, 4, 5, 6, 7, 8]);
        req.extend_from_slice(&42i64.to_le_bytes());
        req.extend_from_slice(&1u32.to_le_bytes());
        req.extend_from_slice(&4u32.to_le_bytes());
        req.extend_from_slice(b"abc\0");
        let r = decode::<NamesRequest>(&req, false, "rq").unwrap();
        let header = r.header.unwrap();
        assert_eq!(header.client, [1, 2, 3, 4, 5, 6, 7, 8]);
        assert_eq!(header.seq, 42);
        assert_eq!(r.body.names, ["abc"]);
        let reply = encode(r.header, &vec![7u8, 9], "rr").unwrap();
        assert_eq!(&reply[4..20], &req[4..20]);
        assert_eq!(&reply[20..], &[2, 0, 0, 0, 7, 9]);
        // A claimed 2^31 names in a few bytes, and truncations, are errors.
        let mut huge = req[..20].to_vec();
        huge.extend_from_slice(&(1u32 << 31).to_le_bytes());
        huge.extend_from_slice(&[0; 8]);
        assert!(decode::<NamesRequest>(&huge, false, "rq").is_err());
        for n in 0..req.len() {
            assert!(
                decode::<NamesRequest>(&req[..n], false, "rq").is_err(),
                "{n}"
            );
        }
        // rmw_fastrtps_cpp: the body alone, both ways.
        let mut fast = vec![0, 1, 0, 0];
        fast.extend_from_slice(&req[20..]);
        let r = decode::<NamesRequest>(&fast, true, "rq").unwrap();
        assert!(r.header.is_none());
        assert_eq!(r.body.names, ["abc"]);
        assert_eq!(
            encode(None, &vec![7u8], "rr").unwrap()[4..],
            [1, 0, 0, 0, 7]
        );
    }

    proptest! {
        #[test]
        fn every_valid_domain_parses(d in 0u16..=MAX_DOMAIN_ID) {
            prop_assert_eq!(domain_id_from_env(Some(&d.to_string())).unwrap(), d);
        }
    }
}
