//! World files: the ground truth a simulation starts from (docs/sim.md, "World files").

use crate::error::{from_toml, SimError};
use crate::geometry::{in_polygon, polygon_defect, segment_distance, MAX_COORDINATE, MIN_FEATURE};
use serde::Deserialize;
use toml::Spanned;

/// A point or vector in the world frame, metres.
pub type Point = [f64; 2];

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct Header {
    name: String,
    bounds: Spanned<[f64; 4]>,
    #[serde(default)]
    carpet_nap: Option<Point>,
    #[serde(default)]
    start: Option<Spanned<[f64; 3]>>,
}

/// A thick segment.
#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Wall {
    /// One end.
    pub from: Point,
    /// The other end.
    pub to: Point,
    /// Thickness, m.
    #[serde(default = "default_thickness")]
    pub thickness: f64,
}

fn default_thickness() -> f64 {
    0.1
}

/// A door: a gap in a wall when open, a wall when closed.
#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Door {
    /// Its name.
    pub name: String,
    /// One jamb.
    pub from: Point,
    /// The other jamb.
    pub to: Point,
    /// Whether it is open.
    pub open: bool,
    /// Thickness when closed, m.
    #[serde(default = "default_thickness")]
    pub thickness: f64,
}

/// A door opened or closed during a run, at a simulated time (Experiment 2 of 5.2.7).
#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DoorEvent {
    /// The door's name (one of the world's doors).
    pub door: String,
    /// When, simulated seconds from the start.
    pub at: f64,
    /// Whether the door is open from then on.
    pub open: bool,
}

/// A polygonal obstacle.
#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Polygon {
    /// Its corners, in order.
    pub points: Vec<Point>,
}

/// A disc: an obstacle, the home base.
#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Circle {
    /// Centre.
    pub center: Point,
    /// Radius, m.
    pub radius: f64,
}

/// A low rock the robot drives over.
#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Rock {
    /// Centre.
    pub center: Point,
    /// Radius, m.
    pub radius: f64,
    /// Height, m.
    #[serde(default = "default_rock_height")]
    pub height: f64,
}

fn default_rock_height() -> f64 {
    0.2
}

/// A quarry producing sample rocks.
#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Quarry {
    /// Its name.
    pub name: String,
    /// Centre.
    pub center: Point,
    /// Radius, m.
    #[serde(default = "default_quarry_radius")]
    pub radius: f64,
    /// Colours of the rocks it produces.
    pub colours: Vec<String>,
    /// Mean seconds between rocks.
    pub mean_interval: f64,
    /// Rocks it can hold.
    #[serde(default = "default_capacity")]
    pub capacity: u32,
    /// Rocks it holds at the start.
    #[serde(default)]
    pub initial: u32,
}

fn default_quarry_radius() -> f64 {
    1.0
}

fn default_capacity() -> u32 {
    10
}

/// A martian: constant velocity, bouncing off the bounds, now and then changing course.
#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Martian {
    /// Its name (the thesis's are Fred, Martianette and Dick).
    #[serde(default)]
    pub name: Option<String>,
    /// Start.
    pub position: Point,
    /// Velocity, m/s.
    pub velocity: Point,
    /// Mean seconds between changes of course.
    #[serde(default = "default_turn_interval")]
    pub turn_interval: f64,
}

fn default_turn_interval() -> f64 {
    300.0
}

/// The light the photocells see.
#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Beacon {
    /// Where it is.
    pub position: Point,
    /// Watts.
    #[serde(default = "default_power")]
    pub power: f64,
}

fn default_power() -> f64 {
    150.0
}

/// An object Tooth can pick up.
#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Toy {
    /// Where it starts.
    pub position: Point,
    /// Radius, m.
    #[serde(default = "default_toy_radius")]
    pub radius: f64,
}

fn default_toy_radius() -> f64 {
    0.025
}

/// A region where the compass is off.
#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CompassAnomaly {
    /// Centre.
    pub center: Point,
    /// Radius, m.
    pub radius: f64,
    /// How far off, degrees.
    pub deviation_deg: f64,
}

/// A named place (a goal of a mission).
#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Landmark {
    /// Its name.
    pub name: String,
    /// Where it is.
    pub position: Point,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct WorldFile {
    world: Header,
    #[serde(default)]
    wall: Vec<Spanned<Wall>>,
    #[serde(default)]
    door: Vec<Spanned<Door>>,
    #[serde(default)]
    door_event: Vec<Spanned<DoorEvent>>,
    #[serde(default)]
    polygon: Vec<Spanned<Polygon>>,
    #[serde(default)]
    circle: Vec<Spanned<Circle>>,
    #[serde(default)]
    rock: Vec<Spanned<Rock>>,
    #[serde(default)]
    home_base: Option<Spanned<Circle>>,
    #[serde(default)]
    quarry: Vec<Spanned<Quarry>>,
    #[serde(default)]
    martian: Vec<Spanned<Martian>>,
    #[serde(default)]
    beacon: Option<Spanned<Beacon>>,
    #[serde(default)]
    toy: Vec<Spanned<Toy>>,
    #[serde(default)]
    compass_anomaly: Vec<Spanned<CompassAnomaly>>,
    #[serde(default)]
    landmark: Vec<Spanned<Landmark>>,
}

/// A world: everything the simulator knows and the robot does not.
#[derive(Debug, Clone, PartialEq)]
pub struct World {
    /// Its name.
    pub name: String,
    /// xmin, ymin, xmax, ymax.
    pub bounds: [f64; 4],
    /// Odometry drift per metre travelled.
    pub carpet_nap: Point,
    /// Where a robot starts unless told otherwise: x, y, heading (rad).
    pub start: Option<[f64; 3]>,
    /// Walls.
    pub walls: Vec<Wall>,
    /// Doors.
    pub doors: Vec<Door>,
    /// Doors opened and closed during the run, in time order.
    pub door_events: Vec<DoorEvent>,
    /// Polygons.
    pub polygons: Vec<Polygon>,
    /// Discs.
    pub circles: Vec<Circle>,
    /// Low rocks.
    pub rocks: Vec<Rock>,
    /// The home base.
    pub home_base: Option<Circle>,
    /// Quarries.
    pub quarries: Vec<Quarry>,
    /// Martians.
    pub martians: Vec<Martian>,
    /// The beacon.
    pub beacon: Option<Beacon>,
    /// Toys.
    pub toys: Vec<Toy>,
    /// Compass anomalies.
    pub compass_anomalies: Vec<CompassAnomaly>,
    /// Named places.
    pub landmarks: Vec<Landmark>,
}

/// The fastest a martian may move, m/s: faster ones would tunnel through the bounds in one step.
const MAX_SPEED: f64 = 100.0;

fn take<T>(v: Vec<Spanned<T>>) -> Vec<T> {
    v.into_iter().map(Spanned::into_inner).collect()
}

fn finite(p: &[f64]) -> bool {
    p.iter().all(|v| v.is_finite())
}

impl World {
    /// Parses a world file's text; `filename` is shown in errors. Everything the physics could
    /// choke on (degenerate or self-crossing polygons, non-finite numbers, sizes below a
    /// millimetre, a start inside an obstacle) is refused here, with the line of its entry.
    pub fn parse(text: &str, filename: &str) -> Result<World, SimError> {
        let file: WorldFile =
            toml::from_str(text).map_err(|e| from_toml("world", filename, text, &e))?;
        let err = |span: std::ops::Range<usize>, msg: String| {
            SimError::at("world", filename, text, span.start, msg)
        };
        let b = *file.world.bounds.get_ref();
        if !finite(&b) || b[2] <= b[0] || b[3] <= b[1] || b.iter().any(|v| v.abs() > MAX_COORDINATE)
        {
            return Err(err(
                file.world.bounds.span(),
                format!("bounds must be [xmin, ymin, xmax, ymax] of finite metres within ±{MAX_COORDINATE} with xmax > xmin and ymax > ymin, found {b:?}"),
            ));
        }
        let inside = |p: &Point| p[0] >= b[0] && p[0] <= b[2] && p[1] >= b[1] && p[1] <= b[3];
        let check_point =
            |p: &Point, span: std::ops::Range<usize>, what: &str| -> Result<(), SimError> {
                if !finite(p) {
                    return Err(err(
                        span,
                        format!("{what} must be finite numbers, found {p:?}"),
                    ));
                }
                if !inside(p) {
                    return Err(err(
                        span,
                        format!("{what} {p:?} lies outside the world's bounds {b:?}"),
                    ));
                }
                Ok(())
            };
        // Every positive quantity says its unit, so that seconds are not called metres.
        let check_positive = |value: f64,
                              least: f64,
                              span: std::ops::Range<usize>,
                              what: &str,
                              unit: &str|
         -> Result<(), SimError> {
            if !(value.is_finite() && value >= least && value > 0.0) {
                let floor = if least > 0.0 {
                    format!(" of at least {least}")
                } else {
                    String::new()
                };
                return Err(err(
                    span,
                    format!(
                        "{what} must be a positive finite number{floor} ({unit}), found {value}"
                    ),
                ));
            }
            Ok(())
        };
        let check_size = |value: f64, span: std::ops::Range<usize>, what: &str| {
            check_positive(value, MIN_FEATURE, span, what, "m")
        };
        if let Some(nap) = &file.world.carpet_nap {
            if !finite(nap) || nap.iter().any(|v| v.abs() >= 1.0) {
                return Err(err(
                    file.world.bounds.span(),
                    format!("carpet_nap must be finite metres of drift per metre travelled, each below 1 in size, found {nap:?}"),
                ));
            }
        }
        for w in &file.wall {
            let wr = w.get_ref();
            check_point(&wr.from, w.span(), "the wall's start")?;
            check_point(&wr.to, w.span(), "the wall's end")?;
            check_size(wr.thickness, w.span(), "a wall's thickness")?;
            if (wr.to[0] - wr.from[0]).hypot(wr.to[1] - wr.from[1]) < MIN_FEATURE {
                return Err(err(
                    w.span(),
                    format!("a wall needs two ends at least {MIN_FEATURE} m apart"),
                ));
            }
        }
        for d in &file.door {
            let dr = d.get_ref();
            check_point(&dr.from, d.span(), "the door's jamb")?;
            check_point(&dr.to, d.span(), "the door's jamb")?;
            check_size(dr.thickness, d.span(), "a door's thickness")?;
            if (dr.to[0] - dr.from[0]).hypot(dr.to[1] - dr.from[1]) < MIN_FEATURE {
                return Err(err(
                    d.span(),
                    format!("a door needs two jambs at least {MIN_FEATURE} m apart"),
                ));
            }
        }
        for e in &file.door_event {
            let er = e.get_ref();
            if !file.door.iter().any(|d| d.get_ref().name == er.door) {
                let names: Vec<&str> = file
                    .door
                    .iter()
                    .map(|d| d.get_ref().name.as_str())
                    .collect();
                let known = if names.is_empty() {
                    "none".to_string()
                } else {
                    names.join(", ")
                };
                return Err(err(
                    e.span(),
                    format!(
                        "a door event names no door \"{}\" (the world's doors: {known})",
                        er.door
                    ),
                ));
            }
            if !(er.at.is_finite() && er.at >= 0.0) {
                return Err(err(
                    e.span(),
                    format!(
                        "a door event's at must be finite seconds, not negative, found {}",
                        er.at
                    ),
                ));
            }
        }
        let mut door_events = take(file.door_event);
        // A stable sort: two events at one time apply in file order.
        door_events.sort_by(|a, b| a.at.total_cmp(&b.at));
        for p in &file.polygon {
            let pts = &p.get_ref().points;
            for q in pts {
                check_point(q, p.span(), "a polygon's point")?;
            }
            if let Some(defect) = polygon_defect(pts) {
                return Err(err(p.span(), defect));
            }
        }
        for c in &file.circle {
            check_point(&c.get_ref().center, c.span(), "a circle's centre")?;
            check_size(c.get_ref().radius, c.span(), "a circle's radius")?;
        }
        for r in &file.rock {
            check_point(&r.get_ref().center, r.span(), "a rock's centre")?;
            check_size(r.get_ref().radius, r.span(), "a rock's radius")?;
            check_size(r.get_ref().height, r.span(), "a rock's height")?;
        }
        if let Some(h) = &file.home_base {
            check_point(&h.get_ref().center, h.span(), "the home base's centre")?;
            check_size(h.get_ref().radius, h.span(), "the home base's radius")?;
        }
        for q in &file.quarry {
            let qr = q.get_ref();
            check_point(&qr.center, q.span(), "a quarry's centre")?;
            check_size(qr.radius, q.span(), "a quarry's radius")?;
            check_positive(
                qr.mean_interval,
                0.0,
                q.span(),
                "a quarry's mean_interval",
                "s",
            )?;
            if qr.colours.is_empty() {
                return Err(err(
                    q.span(),
                    "a quarry needs at least one colour, as in colours = [\"blue\"]".into(),
                ));
            }
            if qr.initial > qr.capacity {
                return Err(err(
                    q.span(),
                    format!(
                        "a quarry's initial rocks ({}) exceed its capacity ({})",
                        qr.initial, qr.capacity
                    ),
                ));
            }
        }
        for m in &file.martian {
            let mr = m.get_ref();
            check_point(&mr.position, m.span(), "a martian's position")?;
            check_positive(
                mr.turn_interval,
                0.0,
                m.span(),
                "a martian's turn_interval",
                "s",
            )?;
            if !finite(&mr.velocity) || mr.velocity[0].hypot(mr.velocity[1]) > MAX_SPEED {
                return Err(err(
                    m.span(),
                    format!(
                        "a martian's velocity must be finite, at most {MAX_SPEED} m/s, found {:?}",
                        mr.velocity
                    ),
                ));
            }
        }
        if let Some(bc) = &file.beacon {
            check_point(&bc.get_ref().position, bc.span(), "the beacon")?;
            check_positive(
                bc.get_ref().power,
                0.0,
                bc.span(),
                "the beacon's power",
                "W",
            )?;
        }
        for t in &file.toy {
            check_point(&t.get_ref().position, t.span(), "a toy")?;
            check_size(t.get_ref().radius, t.span(), "a toy's radius")?;
        }
        for a in &file.compass_anomaly {
            check_point(&a.get_ref().center, a.span(), "a compass anomaly's centre")?;
            check_size(a.get_ref().radius, a.span(), "a compass anomaly's radius")?;
            let dev = a.get_ref().deviation_deg;
            if !(dev.is_finite() && dev.abs() <= 180.0) {
                return Err(err(
                    a.span(),
                    format!("a compass anomaly's deviation_deg must be finite degrees in [-180, 180], found {dev}"),
                ));
            }
        }
        for l in &file.landmark {
            check_point(&l.get_ref().position, l.span(), "a landmark")?;
        }
        let start_span = file.world.start.as_ref().map(|s| s.span());
        // A beacon inside an obstacle would shine on no photocell, and a toy inside one could
        // never be reached: both are refused at their entry, as a start inside one is.
        let mut placed: Vec<(Point, std::ops::Range<usize>, &'static str)> = Vec::new();
        if let Some(bc) = &file.beacon {
            placed.push((bc.get_ref().position, bc.span(), "the beacon"));
        }
        for t in &file.toy {
            placed.push((t.get_ref().position, t.span(), "a toy"));
        }
        let world = World {
            name: file.world.name,
            bounds: b,
            carpet_nap: file.world.carpet_nap.unwrap_or([0.0, 0.0]),
            start: file.world.start.map(|s| {
                let [x, y, h] = s.into_inner();
                [x, y, h.to_radians()]
            }),
            walls: take(file.wall),
            doors: take(file.door),
            door_events,
            polygons: take(file.polygon),
            circles: take(file.circle),
            rocks: take(file.rock),
            home_base: file.home_base.map(Spanned::into_inner),
            quarries: take(file.quarry),
            martians: take(file.martian),
            beacon: file.beacon.map(Spanned::into_inner),
            toys: take(file.toy),
            compass_anomalies: take(file.compass_anomaly),
            landmarks: take(file.landmark),
        };
        for (p, span, what) in placed {
            if let Some(obstacle) = world.obstacle_at(p) {
                return Err(err(
                    span,
                    format!("{what} {p:?} lies inside {obstacle}; expected a place in the open"),
                ));
            }
        }
        if let Some(st) = &start_span {
            if let Err(message) = world.check_start(world.default_start()) {
                return Err(err(st.clone(), message));
            }
        }
        Ok(world)
    }

    /// Why a robot cannot start at `start` (x, y, heading in radians): a non-finite number, a
    /// point outside the bounds or inside an obstacle (a wall, a closed door, a polygon, a circle).
    pub fn check_start(&self, start: [f64; 3]) -> Result<(), String> {
        if !finite(&start) {
            return Err(format!("the start must be finite numbers, found {start:?}"));
        }
        let p = [start[0], start[1]];
        let b = self.bounds;
        if !(p[0] >= b[0] && p[0] <= b[2] && p[1] >= b[1] && p[1] <= b[3]) {
            return Err(format!(
                "the start {p:?} lies outside the world's bounds {b:?}"
            ));
        }
        match self.obstacle_at(p) {
            Some(what) => Err(format!("the start {p:?} lies inside {what}")),
            None => Ok(()),
        }
    }

    /// The obstacle covering a point, described for a message, if any.
    pub fn obstacle_at(&self, p: Point) -> Option<String> {
        for (i, w) in self.walls.iter().enumerate() {
            if segment_distance(p, w.from, w.to) <= w.thickness / 2.0 {
                return Some(format!("wall {} (from {:?} to {:?})", i + 1, w.from, w.to));
            }
        }
        for d in self.doors.iter().filter(|d| !d.open) {
            if segment_distance(p, d.from, d.to) <= d.thickness / 2.0 {
                return Some(format!("the closed door \"{}\"", d.name));
            }
        }
        for (i, poly) in self.polygons.iter().enumerate() {
            if in_polygon(p, &poly.points) {
                return Some(format!("polygon {}", i + 1));
            }
        }
        for (i, c) in self.circles.iter().enumerate() {
            if (p[0] - c.center[0]).hypot(p[1] - c.center[1]) <= c.radius {
                return Some(format!("circle {} (centre {:?})", i + 1, c.center));
            }
        }
        None
    }

    /// Whether a point lies inside the home base.
    pub fn at_home(&self, p: Point) -> bool {
        self.home_base
            .as_ref()
            .is_some_and(|h| (p[0] - h.center[0]).hypot(p[1] - h.center[1]) <= h.radius)
    }

    /// Where a robot starts by default: the world's `start`, else the home base, else the middle.
    pub fn default_start(&self) -> [f64; 3] {
        if let Some(s) = self.start {
            return s;
        }
        if let Some(h) = &self.home_base {
            return [h.center[0], h.center[1], 0.0];
        }
        let b = self.bounds;
        [(b[0] + b[2]) / 2.0, (b[1] + b[3]) / 2.0, 0.0]
    }

    /// The compass deviation at a point, radians (the strongest anomaly covering it).
    pub fn compass_deviation(&self, p: Point) -> f64 {
        self.compass_anomalies
            .iter()
            .filter(|a| (p[0] - a.center[0]).hypot(p[1] - a.center[1]) <= a.radius)
            .map(|a| a.deviation_deg.to_radians())
            .fold(0.0, |acc: f64, d| if d.abs() > acc.abs() { d } else { acc })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_a_small_world() {
        let w = World::parse(
            "[world]\nname = \"t\"\nbounds = [0.0, 0.0, 10.0, 5.0]\n[[wall]]\nfrom = [1.0, 1.0]\nto = [2.0, 1.0]\n[[circle]]\ncenter = [5.0, 2.0]\nradius = 0.5\n",
            "t.toml",
        )
        .unwrap();
        assert_eq!(w.walls.len(), 1);
        assert_eq!(w.walls[0].thickness, 0.1);
        assert_eq!(w.circles[0].radius, 0.5);
    }

    #[test]
    fn a_beacon_or_toy_inside_an_obstacle_is_refused_at_its_line() {
        let head = "[world]\nname = \"t\"\nbounds = [0.0, 0.0, 4.0, 3.0]\n[[circle]]\ncenter = [2.0, 2.0]\nradius = 0.3\n";
        for (extra, what) in [
            ("[beacon]\nposition = [2.1, 2.0]\n", "the beacon"),
            (
                "[[toy]]\nposition = [1.0, 1.0]\n[[toy]]\nposition = [2.0, 1.9]\n",
                "a toy",
            ),
        ] {
            let text = format!("{head}{extra}");
            match World::parse(&text, "t.toml").unwrap_err() {
                SimError::File { line, message, .. } => {
                    let expected = if what == "a toy" { 9 } else { 7 };
                    assert_eq!(line, expected, "{message}");
                    assert!(message.starts_with(what), "{message}");
                    assert!(message.contains("inside circle 1"), "{message}");
                }
                e => panic!("{e:?}"),
            }
        }
        let open =
            format!("{head}[beacon]\nposition = [3.0, 1.0]\n[[toy]]\nposition = [1.0, 1.0]\n");
        assert!(World::parse(&open, "t.toml").is_ok());
    }

    #[test]
    fn errors_name_the_line() {
        let text = "[world]\nname = \"t\"\nbounds = [0.0, 0.0, 10.0, 5.0]\n\n[[polygon]]\npoints = [[1.0, 1.0], [2.0, 2.0]]\n";
        match World::parse(text, "t.toml").unwrap_err() {
            SimError::File { line, message, .. } => {
                assert_eq!(line, 5, "{message}");
                assert!(message.contains("at least 3 points"));
            }
            e => panic!("{e:?}"),
        }
        let text = "[world]\nname = \"t\"\nbounds = [0.0, 0.0, 10.0, 5.0]\n[[circle]]\ncentre = [1.0, 1.0]\nradius = 1.0\n";
        match World::parse(text, "t.toml").unwrap_err() {
            SimError::File { line, message, .. } => {
                assert_eq!(line, 5, "{message}");
                assert!(message.contains("centre"), "{message}");
            }
            e => panic!("{e:?}"),
        }
    }
    /// A small world's text with `extra` appended at line 4.
    fn world_with(extra: &str) -> String {
        format!("[world]\nname = \"t\"\nbounds = [0.0, 0.0, 10.0, 5.0]\n{extra}")
    }

    #[test]
    fn refusals_name_the_entry_line_and_say_what_was_expected() {
        let cases: &[(&str, usize, &str)] = &[
            ("[[polygon]]\npoints = [[1.0, 1.0], [2.0, 1.0], [3.0, 1.0]]\n", 4, "collinear"),
            ("[[polygon]]\npoints = [[1.0, 1.0], [1.0, 1.0], [3.0, 2.0]]\n", 4, "repeated"),
            ("[[polygon]]\npoints = [[1.0, 1.0], [1.000000000001, 1.0], [1.0, 1.000000000001]]\n", 4, "at least"),
            ("[[polygon]]\npoints = [[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]]\n", 4, "crosses itself"),
            ("[[circle]]\ncenter = [1.0, 1.0]\nradius = nan\n", 4, "radius"),
            ("[[circle]]\ncenter = [1.0, 1.0]\nradius = -1.0\n", 4, "positive"),
            ("[[wall]]\nfrom = [1.0, 1.0]\nto = [2.0, 1.0]\nthickness = 0.0\n", 4, "thickness"),
            ("[[door]]\nname = \"d\"\nfrom = [1.0, 1.0]\nto = [1.0, 1.0]\nopen = false\n", 4, "jambs"),
            ("[[quarry]]\nname = \"q\"\ncenter = [1.0, 1.0]\ncolours = [\"blue\"]\nmean_interval = 0.0\n", 4, "(s)"),
            ("[[martian]]\nposition = [1.0, 1.0]\nvelocity = [inf, 0.0]\n", 4, "velocity"),
            ("[[martian]]\nposition = [1.0, 1.0]\nvelocity = [0.1, 0.0]\nturn_interval = -5.0\n", 4, "(s)"),
            ("[[compass_anomaly]]\ncenter = [1.0, 1.0]\nradius = 1.0\ndeviation_deg = nan\n", 4, "deviation_deg"),
            ("\n[[quarryx]]\nname = \"q\"\n", 5, "quarryx"),
        ];
        for (extra, line, needle) in cases {
            match World::parse(&world_with(extra), "t.toml") {
                Err(SimError::File {
                    line: found,
                    message,
                    ..
                }) => {
                    assert_eq!(found, *line, "{extra}: {message}");
                    assert!(message.contains(needle), "{extra}: {message}");
                }
                other => panic!("{extra}: {other:?}"),
            }
        }
    }

    #[test]
    fn a_start_inside_an_obstacle_or_outside_is_refused_at_its_line() {
        let inside = "[world]\nname = \"t\"\nbounds = [0.0, 0.0, 10.0, 5.0]\nstart = [5.0, 2.0, 0.0]\n[[circle]]\ncenter = [5.0, 2.0]\nradius = 0.5\n";
        let e = World::parse(inside, "t.toml").unwrap_err();
        assert!(
            matches!(&e, SimError::File { line: 4, message, .. } if message.contains("circle 1")),
            "{e}"
        );
        let outside =
            "[world]\nname = \"t\"\nbounds = [0.0, 0.0, 10.0, 5.0]\nstart = [50.0, 2.0, 0.0]\n";
        let e = World::parse(outside, "t.toml").unwrap_err();
        assert!(
            matches!(&e, SimError::File { line: 4, message, .. } if message.contains("outside")),
            "{e}"
        );
        let wall = "[world]\nname = \"t\"\nbounds = [0.0, 0.0, 10.0, 5.0]\nstart = [1.5, 1.0, 0.0]\n[[wall]]\nfrom = [1.0, 1.0]\nto = [2.0, 1.0]\n";
        assert!(World::parse(wall, "t.toml")
            .unwrap_err()
            .to_string()
            .contains("wall 1"));
    }

    #[test]
    fn every_accepted_polygon_builds_a_scene() {
        // A comb: concave, thin teeth, many corners; it must triangulate into a scene.
        let mut points = vec![[1.0, 1.0]];
        for k in 0..20 {
            let x = 1.0 + 0.2 * f64::from(k);
            points.push([x + 0.05, 1.0]);
            points.push([x + 0.05, 3.0]);
            points.push([x + 0.1, 3.0]);
            points.push([x + 0.1, 1.0 + 0.001]);
        }
        points.push([5.5, 1.0]);
        points.push([5.5, 0.5]);
        points.push([1.0, 0.5]);
        let list: Vec<String> = points
            .iter()
            .map(|p| format!("[{}, {}]", p[0], p[1]))
            .collect();
        let text = world_with(&format!("[[polygon]]\npoints = [{}]\n", list.join(", ")));
        let world = World::parse(&text, "t.toml").unwrap();
        let robot = crate::robot::Robot::parse(
            "[robot]\nname = \"r\"\nshape = { circle = 0.1 }\n[drive]\nkind = \"synchro\"\nspeed = \"s\"\nturn_rate = \"t\"\n",
            "r.toml",
        )
        .unwrap();
        assert!(crate::physics::Scene::new(&world, &robot, [8.0, 4.0, 0.0]).is_ok());
    }

    #[test]
    fn door_events_name_a_door_and_apply_in_time_order() {
        let door = "[[door]]\nname = \"d\"\nfrom = [4.0, 0.0]\nto = [4.0, 1.0]\nopen = true\n";
        let text = world_with(&format!(
            "{door}[[door_event]]\ndoor = \"d\"\nat = 9.0\nopen = true\n[[door_event]]\ndoor = \"d\"\nat = 3.0\nopen = false\n"
        ));
        let world = World::parse(&text, "t.toml").unwrap();
        let times: Vec<f64> = world.door_events.iter().map(|e| e.at).collect();
        assert_eq!(times, vec![3.0, 9.0]);
        let text = world_with(&format!(
            "{door}[[door_event]]\ndoor = \"e\"\nat = 1.0\nopen = false\n"
        ));
        match World::parse(&text, "t.toml").unwrap_err() {
            SimError::File { line, message, .. } => {
                assert_eq!(line, 9, "{message}");
                assert!(
                    message.contains("no door \"e\"") && message.contains("doors: d"),
                    "{message}"
                );
            }
            e => panic!("{e:?}"),
        }
        let text = world_with(&format!(
            "{door}[[door_event]]\ndoor = \"d\"\nat = -1.0\nopen = false\n"
        ));
        assert!(World::parse(&text, "t.toml").is_err());
    }

    #[test]
    fn a_closed_door_stops_rays_and_an_open_one_does_not() {
        let text =
            world_with("[[door]]\nname = \"d\"\nfrom = [4.0, 0.0]\nto = [4.0, 5.0]\nopen = true\n");
        let world = World::parse(&text, "t.toml").unwrap();
        let robot = crate::robot::Robot::parse(
            "[robot]\nname = \"r\"\nshape = { circle = 0.1 }\n[drive]\nkind = \"synchro\"\nspeed = \"s\"\nturn_rate = \"t\"\n",
            "r.toml",
        )
        .unwrap();
        let mut scene = crate::physics::Scene::new(&world, &robot, [1.0, 2.5, 0.0]).unwrap();
        let far =
            |scene: &crate::physics::Scene| scene.cast([1.0, 2.5], 0.0, 20.0).map(|h| h.distance);
        assert!(far(&scene).is_some_and(|d| d > 8.0));
        scene.set_door(0, false);
        scene.step(0.01);
        assert!(far(&scene).is_some_and(|d| (d - 2.95).abs() < 0.01));
        scene.set_door(0, true);
        scene.step(0.01);
        assert!(far(&scene).is_some_and(|d| d > 8.0));
    }
}
