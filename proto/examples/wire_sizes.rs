//! Prints the encoded size of each lockstep message for a typical step (4 UAVs, 37 detections per report), the
//! figures of the table of what crosses which link (docs/PROTOCOL.md). `cargo run -p convcao-proto --example wire_sizes`
use convcao_proto::messages::*;
use convcao_proto::{ClassId, MonitorPose, Point3, UavId, encode};

fn main() {
    let pose = MonitorPose::new(12.5, -40.25, 1.2);
    let uavs: Vec<UavId> = (0..4).map(UavId).collect();
    let tick = Tick { step: 123, sim_time_s: 246.0, live: uavs.clone() };
    let detection = Detection { class: ClassId::CAR, confidence: 0.8, point: Point3::new(10.1, -20.2, 0.7) };
    let report = DetectionReport { uav: UavId(1), step: 123, pose, altitude: 14.5, detections: vec![detection; 37] };
    let contributions = StepContributions {
        step: 123,
        score: 80.5,
        contributions: uavs.iter().map(|&uav| Contribution { uav, pose, delta: Some(0.25), marginal: 1.5 }).collect(),
    };
    let command = PoseCommand { uav: UavId(1), step: 123, target: pose };
    let cameras = |n: u32| StepCameras {
        step: 123,
        cameras: (0..n)
            .map(|uav| UavCamera {
                uav: UavId(uav),
                pose: CameraPose { position: Point3::new(12.5, -40.25, 14.5), yaw: 1.2, pitch: -0.78, roll: 0.0 },
                intrinsics: Intrinsics { width: 320, height: 240, fx: 160.0, fy: 160.0, cx: 160.0, cy: 120.0 },
            })
            .collect(),
    };
    for (what, n) in [
        ("tick, 4 UAVs", encode(&tick).len()),
        ("detection report, 37 detections", encode(&report).len()),
        ("Δ of 4 UAVs", encode(&contributions).len()),
        ("pose command", encode(&command).len()),
        ("cameras, 4 UAVs", encode(&cameras(4)).len()),
        ("cameras, 64 UAVs", encode(&cameras(64)).len()),
    ] {
        println!("{what:34} {n:6} B");
    }
}
