//! Sensor models against their definitions, and whole runs against the laws of a simulation.

use alfa::{compile, CompileOptions};
use sim::robot::Robot;
use sim::simulation::{Options, Simulation};
use sim::world::World;
use std::path::Path;

fn world(extra: &str) -> World {
    World::parse(
        &format!("[world]\nname = \"test\"\nbounds = [0.0, 0.0, 20.0, 20.0]\n{extra}"),
        "test.toml",
    )
    .unwrap()
}

fn robot(sensors: &str, drive_extra: &str) -> Robot {
    let text = format!(
        "[robot]\nname = \"r\"\nshape = {{ circle = 0.15 }}\ncontrol_rate = 10.0\n[drive]\nkind = \"synchro\"\nspeed = \"_speed\"\nturn_rate = \"_turn\"\nmax_speed = 0.5\n{drive_extra}\n{sensors}"
    );
    Robot::parse(&text, "r.toml").unwrap()
}

fn program(src: &str) -> alfa::runtime::Runtime {
    compile(src, "<t>", Path::new("."), &CompileOptions::default())
        .unwrap()
        .instantiate()
}

const SONAR: &str = "[[sensor]]\nkind = \"sonar\"\ninterface = \"_sonar\"\nx = 0.15\n";

/// The first reading of a robot with one forward sonar, standing still at `start` in `w`.
fn sonar_reading(w: &World, start: [f64; 3]) -> f64 {
    let opts = Options {
        start,
        ..Options::default()
    };
    let mut s = Simulation::new(w.clone(), robot(SONAR, ""), None, opts).unwrap();
    s.advance(0.1);
    s.sensor("_sonar").unwrap()
}

#[test]
fn a_sonar_facing_a_wall_head_on_reads_its_distance() {
    let w = world("[[wall]]\nfrom = [12.0, 0.5]\nto = [12.0, 19.5]\n");
    let r = sonar_reading(&w, [10.0, 10.0, 0.0]);
    // The wall's face is at 11.95; the sonar sits at 10.15: 1.8 m, a multiple of 0.15.
    assert!((r - 1.8).abs() < 1e-6, "{r}");
}

#[test]
fn a_sonar_beyond_half_its_beam_width_from_the_normal_gets_no_echo() {
    let w = world("[[wall]]\nfrom = [12.0, 0.5]\nto = [12.0, 19.5]\n");
    for (deg, echo) in [(10.0_f64, true), (14.0, true), (20.0, false), (40.0, false)] {
        // 20 degrees: beyond half the 30-degree beam (and the 2 degrees of roughness) from the normal.
        let r = sonar_reading(&w, [10.0, 10.0, deg.to_radians()]);
        assert_eq!(r < 6.0, echo, "at {deg} degrees the sonar read {r}");
    }
}

#[test]
fn a_pillar_anywhere_in_the_beam_echoes() {
    let w = world("[[circle]]\ncenter = [11.5, 10.0]\nradius = 0.2\n");
    for dy in [0.0, 0.02, 0.1, 0.2] {
        let r = sonar_reading(&w, [10.0, 10.0 + dy, 0.0]);
        assert!(r < 1.5, "a pillar {dy} m off the axis read {r}");
    }
}

#[test]
fn a_sonar_never_reads_below_its_minimum_range() {
    let w = world("[[circle]]\ncenter = [10.4, 10.0]\nradius = 0.1\n");
    assert_eq!(sonar_reading(&w, [10.0, 10.0, 0.0]), 0.3);
}

#[test]
fn a_bump_sensor_fires_on_contact_and_only_on_its_side() {
    let sensors = "[[sensor]]\nkind = \"bump\"\ninterface = \"_front\"\nangle_deg = 0.0\n[[sensor]]\nkind = \"bump\"\ninterface = \"_rear\"\nangle_deg = 180.0\n";
    let w = world("[[wall]]\nfrom = [11.0, 0.5]\nto = [11.0, 19.5]\n");
    let rt = program("(define-channel speed :maximum 0.3 :actuator \"_speed\") (define-channel f :sensor :bit \"_front\") (define-channel b :sensor :bit \"_rear\")");
    let mut s = Simulation::new(
        w,
        robot(sensors, ""),
        Some(rt),
        Options {
            start: [10.0, 10.0, 0.0],
            ..Options::default()
        },
    )
    .unwrap();
    s.advance(1.0);
    assert_eq!(s.sensor("_front"), Some(0.0), "not there yet");
    s.advance(6.0);
    assert_eq!(s.sensor("_front"), Some(1.0), "pressed against the wall");
    assert_eq!(s.sensor("_rear"), Some(0.0));
    let x = s.true_pose()[0];
    assert!(
        x < 11.0 - 0.05 - 0.15 + 0.02,
        "the wall stops the robot: x = {x}"
    );
    assert!(!s.contacts().is_empty());
}

#[test]
fn a_bumper_feels_a_graze_that_began_and_ended_between_two_readings_once() {
    // Read every 5 s, the robot grazes a pillar 2 cm into its path and slides past it.
    let sensors =
        "[[sensor]]\nkind = \"bump\"\ninterface = \"_front\"\nangle_deg = 0.0\nwidth_deg = 180.0\n";
    let text = format!(
        "[robot]\nname = \"r\"\nshape = {{ circle = 0.15 }}\ncontrol_rate = 0.2\n[drive]\nkind = \"synchro\"\nspeed = \"_speed\"\nturn_rate = \"_turn\"\nmax_speed = 0.5\n{sensors}"
    );
    let w = world("[[circle]]\ncenter = [11.0, 10.25]\nradius = 0.12\n");
    let rt = program("(define-channel speed :maximum 0.3 :actuator \"_speed\") (define-channel f :sensor :bit \"_front\")");
    let mut s = Simulation::new(
        w,
        Robot::parse(&text, "r.toml").unwrap(),
        Some(rt),
        Options {
            start: [10.0, 10.0, 0.0],
            ..Options::default()
        },
    )
    .unwrap();
    let mut readings = Vec::new();
    for k in 1..=3 {
        // Just past each reading, at 5, 10 and 15 s.
        s.advance(5.0 * k as f64 + 0.01);
        readings.push(s.sensor("_front").unwrap());
    }
    let times = |kind: &str| -> Vec<f64> {
        s.events()
            .iter()
            .filter(|e| e.kind == kind)
            .map(|e| e.time)
            .collect()
    };
    let (began, ended) = (times("contact"), times("contact_end"));
    assert_eq!(began.len(), 1, "one graze: {began:?}");
    assert_eq!(ended.len(), 1, "one graze: {ended:?}");
    let (from, to) = (began[0], ended[0]);
    let reading = 5.0 * (from / 5.0).ceil();
    assert!(
        to < reading,
        "the graze ({from} s to {to} s) is over before the reading at {reading} s"
    );
    let felt: Vec<f64> = (1..=3)
        .map(|k| f64::from(u8::from(5.0 * k as f64 == reading)))
        .collect();
    assert_eq!(
        readings, felt,
        "felt at the reading after it, and only there"
    );
}

#[test]
fn the_compass_error_stays_inside_its_bound() {
    let sensors = "[[sensor]]\nkind = \"compass\"\ninterface = \"_compass\"\nnoise_deg = 1.0\n";
    let w =
        world("[[compass_anomaly]]\ncenter = [10.0, 10.0]\nradius = 3.0\ndeviation_deg = 40.0\n");
    for (start, bound) in [([10.0, 10.0, 0.3], 40.0 + 5.0), ([2.0, 2.0, 0.3], 5.0)] {
        let mut s = Simulation::new(
            w.clone(),
            robot(sensors, ""),
            None,
            Options {
                start,
                ..Options::default()
            },
        )
        .unwrap();
        let mut worst: f64 = 0.0;
        for k in 1..200 {
            s.advance(k as f64 * 0.1);
            let err = sim::sensors::wrap(s.sensor("_compass").unwrap() - s.true_pose()[2]);
            worst = worst.max(err.abs().to_degrees());
        }
        assert!(
            worst <= bound,
            "worst compass error {worst} degrees, bound {bound}"
        );
        if bound > 40.0 {
            assert!(
                worst > 35.0,
                "inside the anomaly the compass is off by about 40 degrees: {worst}"
            );
        }
    }
}

/// 20 s of a straight drive at 0.25 m/s on a wheel misaligned by 10 degrees a metre.
fn curling_drive(sensors: &str) -> Simulation {
    let rt = program("(define-channel speed :maximum 0.25 :actuator \"_speed\")");
    let mut s = Simulation::new(
        world(""),
        robot(sensors, "misalignment_deg_per_m = 10.0"),
        Some(rt),
        Options {
            start: [2.0, 10.0, 0.0],
            ..Options::default()
        },
    )
    .unwrap();
    s.advance(20.0);
    s
}

#[test]
fn a_misaligned_wheel_curves_a_straight_drive_by_its_rate() {
    let odo = "[[sensor]]\nkind = \"odometry\"\ninterfaces = { x = \"_x\", y = \"_y\", heading = \"_h\" }\n";
    let s = curling_drive(odo);
    let pose = s.true_pose();
    let poses = s.poses().to_vec();
    let metres = |w: &[[f64; 4]]| -> f64 {
        w.windows(2)
            .map(|p| (p[1][1] - p[0][1]).hypot(p[1][2] - p[0][2]))
            .sum()
    };
    // The curl never exceeds its rating, second by second, and it does curl.
    for w in poses.windows(11) {
        let turned = sim::sensors::wrap(w[10][3] - w[0][3]).abs().to_degrees();
        assert!(
            turned <= 10.0 * metres(w) + 1e-6,
            "turned {turned} degrees over {} m",
            metres(w)
        );
    }
    let travelled = metres(&poses);
    assert!(
        pose[2].abs().to_degrees() > 1.0,
        "a misaligned wheel curves the path: heading {} after {travelled} m",
        pose[2].to_degrees()
    );
    // Dead reckoning does not see the curve: it believes the robot went straight.
    assert!(s.sensor("_h").unwrap().abs() < 1e-6);
}

#[test]
fn odometry_heading_from_the_gyro_follows_the_curl_within_the_gyros_drift() {
    let sensors = "[[sensor]]\nkind = \"gyro\"\ninterface = \"_g\"\ndrift_deg_per_hour = 36.0\n\
                   [[sensor]]\nkind = \"odometry\"\ninterfaces = { x = \"_x\", y = \"_y\", heading = \"_h\" }\n\
                   heading_from = \"gyro\"\n";
    let s = curling_drive(sensors);
    let truth = s.true_pose();
    let believed = s.sensor("_h").unwrap();
    assert!(truth[2].abs().to_degrees() > 1.0, "the wheel curls");
    // 36 degrees an hour for 20 s is 0.2 degrees; the reading is the last control cycle's, up to
    // 0.1 s (0.05 degrees of curl) old.
    let off = sim::sensors::wrap(believed - truth[2]).abs().to_degrees();
    assert!(
        (0.1..=0.3).contains(&off),
        "heading {off} degrees off the truth"
    );
    // With the heading right, the position follows the curved path closely.
    let (x, y) = (s.sensor("_x").unwrap(), s.sensor("_y").unwrap());
    assert!((x - truth[0]).hypot(y - truth[1]) < 0.05);
}

#[test]
fn odometry_heading_from_the_gyro_needs_a_gyro() {
    let text = "[robot]\nname = \"r\"\nshape = { circle = 0.15 }\n[drive]\nkind = \"synchro\"\n\
                speed = \"_speed\"\nturn_rate = \"_turn\"\n[[sensor]]\nkind = \"odometry\"\n\
                interfaces = { x = \"_x\", y = \"_y\", heading = \"_h\" }\nheading_from = \"gyro\"\n";
    let err = Robot::parse(text, "r.toml").unwrap_err().to_string();
    assert!(err.contains("needs a gyro sensor"), "{err}");
    assert!(err.contains("r.toml"), "{err}");
    let bad = text.replace("heading_from = \"gyro\"", "heading_from = \"compass\"");
    let err = Robot::parse(&bad, "r.toml").unwrap_err().to_string();
    assert!(
        err.contains("heading_from") || err.contains("unknown variant"),
        "{err}"
    );
}

#[test]
fn the_same_seed_gives_the_same_trajectory_bit_for_bit() {
    let src = "(define-channel range :sensor :analog \"_sonar\") (define-channel speed :minimum 0.4 :actuator \"_speed\")
               (define-channel turn :maximum 0.0 :actuator \"_turn\")
               (define-module m (drive speed (/ range 4.0)) (if (< range 1.0) (drive turn 0.8)))";
    let w = world("[[circle]]\ncenter = [14.0, 10.0]\nradius = 1.0\n[[polygon]]\npoints = [[3.0, 3.0], [5.0, 3.0], [4.0, 6.0]]\n");
    let run = |seed| {
        let rt = program(src);
        let mut s = Simulation::new(
            w.clone(),
            robot(SONAR, ""),
            Some(rt),
            Options {
                seed,
                start: [10.0, 10.0, 0.0],
                ..Options::default()
            },
        )
        .unwrap();
        s.advance(120.0);
        s.poses().to_vec()
    };
    let (a, b) = (run(3), run(3));
    assert_eq!(a.len(), b.len());
    assert!(a
        .iter()
        .zip(&b)
        .all(|(x, y)| x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits())));
    assert!(a.last().unwrap()[1] != 10.0, "the robot moved");
}

#[test]
fn a_program_reading_a_sensor_the_robot_lacks_is_refused() {
    let rt = program("(define-channel x :sensor :analog \"_lidar\")");
    let err = Simulation::new(world(""), robot(SONAR, ""), Some(rt), Options::default())
        .err()
        .unwrap();
    assert!(
        err.to_string().contains("_lidar") && err.to_string().contains("_sonar"),
        "{err}"
    );
    let rt = program("(define-channel x :sensor :bit \"_sonar\")");
    let err = Simulation::new(world(""), robot(SONAR, ""), Some(rt), Options::default())
        .err()
        .unwrap();
    assert!(err.to_string().contains("analog"), "{err}");
}

/// The reading of a forward photocell of a robot standing at (10, 10) facing east, the beacon
/// 2 m ahead, with `between` (world tables) in the way.
fn photocell_reading(between: &str) -> f64 {
    let w = world(&format!(
        "[beacon]\nposition = [12.0, 10.0]\npower = 150.0\n{between}"
    ));
    let cell = "[[sensor]]\nkind = \"photocell\"\ninterface = \"_photo\"\nangle_deg = 0.0\n";
    let opts = Options {
        start: [10.0, 10.0, 0.0],
        ..Options::default()
    };
    let mut s = Simulation::new(w, robot(cell, ""), None, opts).unwrap();
    s.advance(0.1);
    s.sensor("_photo").unwrap()
}

#[test]
fn a_toy_does_not_shade_a_photocell_but_an_obstacle_does() {
    let open = photocell_reading("");
    assert!((open - 150.0 / 4.0).abs() < 1e-9, "{open}");
    let toy = photocell_reading("[[toy]]\nposition = [11.0, 10.0]\nradius = 0.025\n");
    assert_eq!(toy, open);
    let pillar = photocell_reading("[[circle]]\ncenter = [11.0, 10.0]\nradius = 0.1\n");
    assert_eq!(pillar, 0.0);
}

#[test]
fn the_orbiter_reports_late_and_noisy_and_only_when_declared() {
    let w = world("[[martian]]\nname = \"fred\"\nposition = [10.0, 10.0]\nvelocity = [0.1, 0.0]\nturn_interval = 1e9\n");
    let orbiter = "[[sensor]]\nkind = \"orbiter\"\nperiod = 10.0\ndelay = 5.0\nnoise = 0.5\n";
    let mut s = Simulation::new(w.clone(), robot(orbiter, ""), None, Options::default()).unwrap();
    s.advance(4.0);
    assert!(
        s.martian_reports().is_empty(),
        "nothing before the first report arrives"
    );
    s.advance(12.0);
    let reports = s.martian_reports();
    assert_eq!(reports.len(), 1);
    assert_eq!(reports[0].name, "fred");
    // Seen at t = 0 (arrived at 5); the one seen at 10 arrives only at 15.
    assert_eq!(reports[0].seen, 0.0);
    let truth = s.martian_positions()[0];
    let off = (reports[0].position[0] - 10.0).hypot(reports[0].position[1] - 10.0);
    assert!(off > 0.0 && off < 3.0, "noisy about where fred was: {off}");
    assert!(truth[0] > 11.0, "fred has moved on since: {truth:?}");
    let mut plain = Simulation::new(w, robot("", ""), None, Options::default()).unwrap();
    plain.advance(30.0);
    assert!(
        plain.martian_reports().is_empty(),
        "no orbiter declared, no feed"
    );
}

#[test]
fn a_martian_walks_past_the_robot_without_moving_it_and_the_sonar_still_sees_it() {
    // Fred walks straight through where a standing robot is (5.4.3.1: straight lines at
    // constant velocities), leaving it where it stood, touching nothing.
    let w = world("[[martian]]\nname = \"fred\"\nposition = [6.0, 10.0]\nvelocity = [-0.2, 0.0]\nturn_interval = 1e9\n");
    let start = [2.0, 10.0, 0.0];
    let opts = Options {
        start,
        ..Options::default()
    };
    let mut s = Simulation::new(w.clone(), robot(SONAR, ""), None, opts).unwrap();
    s.advance(5.0);
    let ahead = s.sensor("_sonar").unwrap();
    assert!(ahead < 3.5, "the sonar sees fred coming: {ahead}");
    s.advance(30.0);
    let fred = s.martian_positions()[0];
    assert!(
        fred[0] < start[0] - 0.8,
        "fred went straight on, through: {fred:?}"
    );
    let pose = s.true_pose();
    assert!(
        (pose[0] - start[0]).hypot(pose[1] - start[1]) < 1e-3,
        "the robot was not moved: {pose:?}"
    );
    assert!(s.contacts().is_empty(), "no contact: {:?}", s.contacts());
}

#[test]
fn a_martian_turning_often_keeps_to_about_its_own_speed_however_long_it_walks() {
    // Each change of course draws a speed from half to one and a half times the martian's
    // own (0.1 m/s), so two thousand turns later it still walks no faster than 0.15 m/s.
    let w = world(
        "[[martian]]\nposition = [10.0, 10.0]\nvelocity = [0.1, 0.0]\nturn_interval = 10.0\n",
    );
    let mut s = Simulation::new(w, robot("", ""), None, Options::default()).unwrap();
    let (mut fastest, mut slowest) = (0.0_f64, f64::INFINITY);
    let mut last = s.martian_positions()[0];
    for k in 1..=2000 {
        s.advance(k as f64 * 10.0);
        let now = s.martian_positions()[0];
        // A turn or a bounce inside the 10 s only shortens the way made good.
        let made_good = (now[0] - last[0]).hypot(now[1] - last[1]) / 10.0;
        (fastest, slowest) = (fastest.max(made_good), slowest.min(made_good));
        last = now;
    }
    assert!(
        fastest <= 0.15 + 1e-3,
        "no faster than 1.5 times its own: {fastest}"
    );
    assert!(fastest > 0.12, "it still changes speed: {fastest}");
    assert!(slowest > 0.0, "it never stops: {slowest}");
}

/// Whether a robot closing its gripper (with `miss`) on a toy between its jaws holds it.
fn grasps(miss: f64, seed: u64) -> bool {
    let w = world("[[toy]]\nposition = [10.18, 10.0]\nradius = 0.025\n");
    let sensors = format!(
        "[gripper]\nclose = \"_close\"\nraise = \"_raise\"\nmiss = {miss:?}\n[[sensor]]\nkind = \"grasp\"\ninterface = \"_grasp\"\n"
    );
    let rt = program("(define-channel close :priority :false grip :actuator \"_close\") (define-channel held :sensor :bit \"_grasp\") (define-module grip (drive close :true))");
    let opts = Options {
        start: [10.0, 10.0, 0.0],
        seed,
        ..Options::default()
    };
    let mut s = Simulation::new(w, robot(&sensors, ""), Some(rt), opts).unwrap();
    s.advance(0.5);
    s.sensor("_grasp").unwrap() == 1.0
}

#[test]
fn a_gripper_that_misses_sometimes_holds_a_toy_and_sometimes_not() {
    assert!(grasps(0.0, 1));
    assert!(!grasps(1.0, 1));
    let held = (0..40).filter(|&seed| grasps(0.5, seed)).count();
    assert!((8..=32).contains(&held), "held {held} of 40");
}
