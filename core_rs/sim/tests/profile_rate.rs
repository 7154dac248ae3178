//! The step loop's opt-in profile and the robot file's physics rate.

use alfa::{compile, CompileOptions};
use sim::robot::Robot;
use sim::simulation::{Options, Simulation};
use sim::world::World;
use std::path::Path;

fn world() -> World {
    World::parse(
        "[world]\nname = \"test\"\nbounds = [0.0, 0.0, 20.0, 20.0]\n[[wall]]\nfrom = [15.0, 0.5]\nto = [15.0, 19.5]\n",
        "test.toml",
    )
    .unwrap()
}

fn robot(header_extra: &str) -> Robot {
    let text = format!(
        "[robot]\nname = \"r\"\nshape = {{ circle = 0.15 }}\ncontrol_rate = 10.0\n{header_extra}\n[drive]\nkind = \"synchro\"\nspeed = \"_speed\"\nturn_rate = \"_turn\"\nmax_speed = 0.5\n[[sensor]]\nkind = \"sonar\"\ninterface = \"_sonar\"\nx = 0.15\n"
    );
    Robot::parse(&text, "r.toml").unwrap()
}

/// Drives at constant commands (0.1 m/s, turning 0.5 rad/s), as sim_speed's constant program.
fn program() -> alfa::runtime::Runtime {
    let src = "(define-channel speed :maximum 0.1 :actuator \"_speed\") \
               (define-channel turn :maximum 0.5 :actuator \"_turn\")";
    compile(src, "<t>", Path::new("."), &CompileOptions::default())
        .unwrap()
        .instantiate()
}

fn run(robot: Robot, options: Options, until: f64) -> Simulation {
    let mut s = Simulation::new(world(), robot, Some(program()), options).unwrap();
    s.advance(until);
    s
}

fn start() -> Options {
    Options {
        start: [10.0, 10.0, 0.0],
        ..Options::default()
    }
}

#[test]
fn an_unprofiled_run_has_no_profile() {
    let s = run(robot(""), start(), 1.0);
    assert!(s.profile().is_none());
}

#[test]
fn a_profile_counts_every_step_and_cycle_and_its_layers_add_up() {
    let options = Options {
        profile: true,
        ..start()
    };
    let s = run(robot(""), options, 10.0);
    let p = s.profile().unwrap();
    assert_eq!(p.steps, 600, "60 steps a second for 10 s");
    assert_eq!(p.control_cycles, 100, "10 cycles a second for 10 s");
    assert_eq!(p.total(), p.sensors + p.control + p.physics + p.rest);
    assert!(p.physics > std::time::Duration::ZERO);
}

#[test]
fn profiling_leaves_the_run_unchanged() {
    let plain = run(robot(""), start(), 20.0);
    let profiled = run(
        robot(""),
        Options {
            profile: true,
            ..start()
        },
        20.0,
    );
    assert_eq!(plain.poses(), profiled.poses());
    assert_eq!(plain.sensor("_sonar"), profiled.sensor("_sonar"));
}

#[test]
fn the_robot_files_physics_rate_sets_the_step_and_an_option_overrides_it() {
    let profiled = |robot: Robot, rate: Option<f64>| {
        let options = Options {
            profile: true,
            physics_rate: rate,
            ..start()
        };
        run(robot, options, 2.0).profile().unwrap().steps
    };
    assert_eq!(robot("").physics_rate, 60.0);
    assert_eq!(profiled(robot("physics_rate = 20.0"), None), 40);
    assert_eq!(profiled(robot("physics_rate = 20.0"), Some(120.0)), 240);
    assert_eq!(profiled(robot(""), None), 120);
}
