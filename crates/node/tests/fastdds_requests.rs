//! A parameter request in rmw_fastrtps_cpp's convention (no header in the payload; the request
//! carries a related sample identity, the reply names the request's sample identity in its
//! inline QoS), from a second rustdds participant on the loopback interface. Cyclone DDS's
//! convention is tested from Cyclone itself (`cargo xtask ros2`).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use gtd_node::params::{kind, NamesRequest, ParameterValue};
use gtd_node::raw::{CdrPayload, RawCdr};
use gtd_node::{Node, NodeOptions};
use rustdds::policy::{Durability, History, Reliability};
use rustdds::{
    DomainParticipantBuilder, QosPolicyBuilder, RTPSEntity, SampleIdentity, SequenceNumber,
    TopicKind, WriteOptionsBuilder,
};

#[test]
fn a_fast_dds_style_client_is_answered_by_sample_identity() {
    // Apart from `cargo xtask ros2` (domains 100–199) and a ROS 2 system on domain 0.
    let domain = 200 + (std::process::id() % 30) as u16;
    let options = NodeOptions {
        domain_id: domain,
        loopback_only: true,
        ..NodeOptions::default()
    };
    let node = Node::new(options).unwrap();
    let pipeline =
        gtd_pipeline::Pipeline::new(gtd_pipeline::preset("scenario4-prescan").unwrap()).unwrap();
    let stop = AtomicBool::new(false);
    std::thread::scope(|scope| {
        let running = scope.spawn(|| node.run(pipeline, &stop, |_| {}));
        let client = DomainParticipantBuilder::new(domain)
            .with_only_networks([std::net::Ipv4Addr::LOCALHOST])
            .build()
            .unwrap();
        let qos = QosPolicyBuilder::new()
            .reliability(Reliability::Reliable {
                max_blocking_time: rustdds::Duration::from_millis(100),
            })
            .durability(Durability::Volatile)
            .history(History::KeepLast { depth: 10 })
            .build();
        let rq = client
            .create_topic(
                "rq/gtd/get_parametersRequest".into(),
                "rcl_interfaces::srv::dds_::GetParameters_Request_".into(),
                &qos,
                TopicKind::NoKey,
            )
            .unwrap();
        let rr = client
            .create_topic(
                "rr/gtd/get_parametersReply".into(),
                "rcl_interfaces::srv::dds_::GetParameters_Response_".into(),
                &qos,
                TopicKind::NoKey,
            )
            .unwrap();
        let writer = client
            .create_publisher(&qos)
            .unwrap()
            .create_datawriter_no_key::<CdrPayload, RawCdr>(&rq, None)
            .unwrap();
        let mut reader = client
            .create_subscriber(&qos)
            .unwrap()
            .create_datareader_no_key::<CdrPayload, RawCdr>(&rr, None)
            .unwrap();
        let request = gtd_ros::to_cdr(
            &NamesRequest {
                names: vec!["grid.voxel_size".into()],
            },
            "request",
        )
        .unwrap();
        let end = Instant::now() + Duration::from_secs(30);
        let mut answer = None;
        'outer: while Instant::now() < end {
            // As rmw_fastrtps_cpp: the client's reply reader in the related sample identity.
            let options = WriteOptionsBuilder::new()
                .related_sample_identity(SampleIdentity {
                    writer_guid: reader.guid(),
                    sequence_number: SequenceNumber::new(0),
                })
                .build();
            let sent = writer
                .write_with_options(CdrPayload(request.clone()), options)
                .unwrap();
            let wait = Instant::now() + Duration::from_millis(500);
            while Instant::now() < wait {
                while let Ok(Some(s)) = reader.take_next_sample() {
                    if s.sample_info().related_sample_identity() == Some(sent) {
                        answer = Some(s.into_value());
                        break 'outer;
                    }
                }
                std::thread::sleep(Duration::from_millis(20));
            }
        }
        stop.store(true, Ordering::SeqCst);
        running.join().unwrap().unwrap();
        let answer = answer.expect("no reply naming the request's sample identity within 30 s");
        let values: Vec<ParameterValue> = gtd_ros::from_cdr_owned(&answer.0, "reply").unwrap();
        assert_eq!(values.len(), 1);
        assert_eq!(values[0].kind, kind::DOUBLE);
        assert_eq!(values[0].double_value, 0.01);
    });
}
