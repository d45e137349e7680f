//! Round-trip and rejection tests for every message of the wire.

use convcao_proto::messages::*;
use convcao_proto::{ClassId, DecodeError, Message, MonitorPose, PROTOCOL_VERSION, Point3, UavId, decode, encode};
use proptest::prelude::*;

fn frame(w: u32, h: u32) -> SensorFrame {
    let n = (w * h) as usize;
    SensorFrame {
        uav: UavId(1),
        step: 7,
        camera: CameraPose { position: Point3::new(1.0, 2.0, 14.0), yaw: 0.3, pitch: -0.785, roll: 0.0 },
        intrinsics: Intrinsics { width: w, height: h, fx: 160.0, fy: 160.0, cx: w as f64 / 2.0, cy: h as f64 / 2.0 },
        rgb: (0..n * 3).map(|i| (i % 251) as u8).collect(),
        depth: (0..n).map(|i| (i % 97) as f32 * 0.5).collect(),
    }
}

fn report() -> DetectionReport {
    DetectionReport {
        uav: UavId(2),
        step: 3,
        pose: MonitorPose::new(5.0, -4.0, 1.0),
        altitude: 14.5,
        detections: vec![
            Detection { class: ClassId::CAR, confidence: 0.9, point: Point3::new(10.0, 3.0, 0.7) },
            Detection { class: ClassId::PERSON, confidence: 0.4, point: Point3::new(-2.0, 8.0, 0.9) },
        ],
    }
}

fn contributions() -> StepContributions {
    StepContributions {
        step: 9,
        score: 12.5,
        contributions: vec![
            Contribution { uav: UavId(0), pose: MonitorPose::new(0.0, 0.0, 0.0), delta: Some(0.25), marginal: 2.5 },
            Contribution { uav: UavId(1), pose: MonitorPose::new(3.0, 1.0, 2.0), delta: None, marginal: 0.0 },
        ],
    }
}

fn round_trip<M: Message + PartialEq + std::fmt::Debug>(m: &M) {
    let bytes = encode(m);
    assert_eq!(&decode::<M>(&bytes).unwrap(), m);
}

#[test]
fn every_message_round_trips() {
    round_trip(&frame(32, 24));
    round_trip(&UavState {
        uav: UavId(4),
        step: 1,
        pose: MonitorPose::new(1.0, 2.0, -3.0),
        altitude: 15.0,
        velocity: [0.5, -0.5],
        collided: true,
    });
    round_trip(&Tick { step: 5, sim_time_s: 10.0, live: vec![UavId(0), UavId(3)] });
    round_trip(&PoseCommand { uav: UavId(1), step: 5, target: MonitorPose::new(1.0, 1.0, 1.0) });
    round_trip(&SpawnRequest { uav: UavId(1), slot: Some(1), start: None });
    round_trip(&DespawnRequest { uav: UavId(1) });
    round_trip(&report());
    round_trip(&contributions());
    round_trip(&GroundTruth {
        step: 2,
        objects: vec![TruthObject { id: 9, class: ClassId::TRUCK, position: Point3::new(1.0, 2.0, 1.5), areas: 0b001 }],
    });
}

#[test]
fn a_full_size_frame_fits_the_limit() {
    let f = frame(1024, 1024);
    let bytes = encode(&f);
    assert!(bytes.len() <= SensorFrame::MAX_BYTES, "{} bytes", bytes.len());
    assert_eq!(decode::<SensorFrame>(&bytes).unwrap().depth.len(), 1024 * 1024);
}

#[test]
fn header_errors_are_typed() {
    let good = encode(&report());
    assert_eq!(decode::<DetectionReport>(&good[..3]), Err(DecodeError::TooShort(3)));
    let mut bad_magic = good.clone();
    bad_magic[0] = b'X';
    assert_eq!(decode::<DetectionReport>(&bad_magic), Err(DecodeError::BadMagic));
    let mut other_version = good.clone();
    other_version[2..4].copy_from_slice(&(PROTOCOL_VERSION + 1).to_le_bytes());
    assert_eq!(decode::<DetectionReport>(&other_version), Err(DecodeError::Version { got: PROTOCOL_VERSION + 1 }));
    assert!(matches!(decode::<StepContributions>(&good), Err(DecodeError::WrongKind { .. })));
    let mut trailing = good.clone();
    trailing.push(0);
    assert_eq!(decode::<DetectionReport>(&trailing), Err(DecodeError::TrailingBytes(1)));
    let truncated = &good[..good.len() - 3];
    assert!(matches!(decode::<DetectionReport>(truncated), Err(DecodeError::Malformed(_))));
}

#[test]
fn oversized_payloads_are_refused_before_decoding() {
    let mut r = report();
    r.detections = vec![r.detections[0]; MAX_DETECTIONS * 3];
    let bytes = encode(&r);
    assert!(matches!(decode::<DetectionReport>(&bytes), Err(DecodeError::Oversized { .. })));
    // Within the byte limit but over the item limit.
    r.detections.truncate(MAX_DETECTIONS + 1);
    let bytes = encode(&r);
    assert!(bytes.len() <= DetectionReport::MAX_BYTES, "the item limit is the one tested here");
    assert!(matches!(decode::<DetectionReport>(&bytes), Err(DecodeError::Invalid(_))));
}

#[test]
fn non_finite_and_out_of_range_values_are_invalid() {
    let mut r = report();
    r.detections[1].point.y = f64::NAN;
    let e = decode::<DetectionReport>(&encode(&r)).unwrap_err();
    assert!(matches!(&e, DecodeError::Invalid(v) if v.field == "detections.point"), "{e}");

    let mut r = report();
    r.detections[0].confidence = 1.5;
    assert!(matches!(decode::<DetectionReport>(&encode(&r)), Err(DecodeError::Invalid(_))));

    let cmd = PoseCommand { uav: UavId(0), step: 0, target: MonitorPose { x: f64::INFINITY, y: 0.0, yaw: 0.0 } };
    assert!(matches!(decode::<PoseCommand>(&encode(&cmd)), Err(DecodeError::Invalid(_))));

    let mut c = contributions();
    c.contributions[0].delta = Some(f64::NEG_INFINITY);
    assert!(matches!(decode::<StepContributions>(&encode(&c)), Err(DecodeError::Invalid(_))));

    // Every kind of bad depth, inside the first block of the check and past it.
    for (at, bad) in [(5, f32::NAN), (300, f32::NAN), (5, f32::INFINITY), (1000, f32::NEG_INFINITY), (1023, 1e5)] {
        let mut f = frame(32, 32);
        f.depth[at] = bad;
        let e = decode::<SensorFrame>(&encode(&f)).unwrap_err();
        assert!(matches!(&e, DecodeError::Invalid(v) if v.field == "depth"), "{bad} at {at}: {e}");
    }
    let mut f = frame(32, 32);
    f.depth[700] = -3.0; // finite and below the limit: accepted, as it always was
    assert!(decode::<SensorFrame>(&encode(&f)).is_ok());
    let mut f = frame(8, 8);
    f.rgb.pop();
    assert!(matches!(decode::<SensorFrame>(&encode(&f)), Err(DecodeError::Invalid(_))));
    let mut f = frame(8, 8);
    f.intrinsics.width = 4096;
    assert!(matches!(decode::<SensorFrame>(&encode(&f)), Err(DecodeError::Invalid(_))));

    let state = UavState {
        uav: UavId(4),
        step: 1,
        pose: MonitorPose::new(1.0, 2.0, 0.0),
        altitude: f64::NAN,
        velocity: [0.0, 0.0],
        collided: false,
    };
    assert!(matches!(decode::<UavState>(&encode(&state)), Err(DecodeError::Invalid(v)) if v.field == "altitude"));
    let tick = Tick { step: 1, sim_time_s: f64::INFINITY, live: vec![] };
    assert!(matches!(decode::<Tick>(&encode(&tick)), Err(DecodeError::Invalid(_))));
    let tick = Tick { step: 1, sim_time_s: 1.0, live: vec![UavId(0); MAX_UAVS + 1] };
    assert!(matches!(decode::<Tick>(&encode(&tick)), Err(DecodeError::Invalid(v)) if v.field == "live"));
    let truth = GroundTruth {
        step: 0,
        objects: vec![TruthObject { id: 1, class: ClassId::CAR, position: Point3::new(0.0, f64::NAN, 0.0), areas: 0 }],
    };
    assert!(matches!(decode::<GroundTruth>(&encode(&truth)), Err(DecodeError::Invalid(_))));
    let s = SpawnRequest { uav: UavId(0), slot: None, start: Some(MonitorPose { x: 0.0, y: 0.0, yaw: f64::NAN }) };
    assert!(matches!(decode::<SpawnRequest>(&encode(&s)), Err(DecodeError::Invalid(_))));
    let s = SpawnRequest { uav: UavId(0), slot: Some(10_000), start: None };
    assert!(matches!(decode::<SpawnRequest>(&encode(&s)), Err(DecodeError::Invalid(_))));
}

#[test]
fn a_huge_claimed_length_does_not_allocate_or_panic() {
    // Header of a report, then varint-encoded fields claiming u64::MAX detections.
    let mut bytes = encode(&report());
    bytes.truncate(6);
    bytes.extend_from_slice(&[2, 3]); // uav, step
    bytes.extend_from_slice(&[0u8; 24]); // pose
    bytes.extend_from_slice(&14.0f64.to_le_bytes());
    bytes.push(253);
    bytes.extend_from_slice(&u64::MAX.to_le_bytes());
    assert!(decode::<DetectionReport>(&bytes).is_err());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    /// Arbitrary bytes never panic any decoder.
    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
        let _ = decode::<SensorFrame>(&bytes);
        let _ = decode::<UavState>(&bytes);
        let _ = decode::<Tick>(&bytes);
        let _ = decode::<PoseCommand>(&bytes);
        let _ = decode::<SpawnRequest>(&bytes);
        let _ = decode::<DespawnRequest>(&bytes);
        let _ = decode::<DetectionReport>(&bytes);
        let _ = decode::<StepContributions>(&bytes);
        let _ = decode::<GroundTruth>(&bytes);
    }

    /// A valid header followed by random bytes never panics either.
    #[test]
    fn random_bodies_never_panic(body in proptest::collection::vec(any::<u8>(), 0..256)) {
        let mut bytes = encode(&report());
        bytes.truncate(6);
        bytes.extend_from_slice(&body);
        let _ = decode::<DetectionReport>(&bytes);
    }

    /// Any finite report round-trips exactly.
    #[test]
    fn finite_reports_round_trip(
        dets in proptest::collection::vec((0u16..3, 0.0f32..=1.0, -1e4f64..1e4, -1e4f64..1e4, 0.0f64..50.0), 0..64),
        x in -1e4f64..1e4, y in -1e4f64..1e4, yaw in -3.0f64..3.0,
    ) {
        let r = DetectionReport {
            uav: UavId(1), step: 1, pose: MonitorPose::new(x, y, yaw), altitude: 14.0,
            detections: dets.into_iter()
                .map(|(c, conf, x, y, z)| Detection { class: ClassId(c), confidence: conf, point: Point3::new(x, y, z) })
                .collect(),
        };
        prop_assert_eq!(decode::<DetectionReport>(&encode(&r)).unwrap(), r);
    }
}
