//! The rapier2d scene: static obstacles from a world, the robot's body, toys and martians; and the
//! ray casts every range sensor is built on. Physics runs in f32; the rest of the simulator in f64.

use crate::geometry::triangulate;
use crate::robot::{Robot, Shape};
use crate::world::{Point, World};
use rapier2d::prelude::*;

/// The robot's body touches everything but martians.
const ROBOT_GROUPS: InteractionGroups =
    InteractionGroups::new(Group::GROUP_1, Group::ALL, InteractionTestMode::And);
/// A martian never touches the robot: the thesis's martians are "simple, Newtonian creatures"
/// that "move in straight lines at constant velocities" (5.4.3.1), through boulders (kinematic
/// bodies meet nothing static) and past the rover alike. As solid bodies they shoved the
/// 1,100 kg Robbie metres at a time, which no odometry counts. The cameras still see them.
const MARTIAN_GROUPS: InteractionGroups = InteractionGroups::new(
    Group::GROUP_2,
    Group::ALL.difference(Group::GROUP_1),
    InteractionTestMode::And,
);

/// What a collider stands for, kept in its user data.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tag {
    /// A wall, door, polygon or circle of the world, or its boundary.
    Obstacle = 1,
    /// A toy.
    Toy = 2,
    /// A martian.
    Martian = 3,
    /// The robot.
    Robot = 4,
}

impl Tag {
    fn of(data: u128) -> Option<Tag> {
        match data {
            1 => Some(Tag::Obstacle),
            2 => Some(Tag::Toy),
            3 => Some(Tag::Martian),
            4 => Some(Tag::Robot),
            _ => None,
        }
    }
}

/// A ray's first hit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Distance along the ray, m.
    pub distance: f64,
    /// The surface normal at the hit, world frame.
    pub normal: [f64; 2],
    /// What was hit.
    pub tag: Tag,
    /// Which collider was hit (to tell one surface from another).
    pub collider: ColliderHandle,
}

/// The physics scene.
pub struct Scene {
    /// rapier's state.
    pub physics: PhysicsWorld,
    /// The robot's body.
    pub robot: RigidBodyHandle,
    /// The robot's collider.
    pub robot_collider: ColliderHandle,
    /// One body per toy, in world order.
    pub toys: Vec<(RigidBodyHandle, ColliderHandle)>,
    /// One body per martian, in world order.
    pub martians: Vec<RigidBodyHandle>,
    /// One collider per door, in world order: enabled while the door is closed.
    pub doors: Vec<ColliderHandle>,
    /// Whether the next step must run whatever the bodies do: a toy was placed, a door moved or
    /// a martian steered since the last one, which rapier's broad phase has yet to see.
    changed: bool,
    /// Whether a step with everything at rest is taken all the same (see [`Scene::step`]).
    pub step_at_rest: bool,
    /// Steps not taken because nothing would have moved.
    pub resting_steps: u64,
}

fn v(p: Point) -> Vector {
    Vector::new(p[0] as f32, p[1] as f32)
}

/// A thick segment as a rotated box.
fn slab(from: Point, to: Point, thickness: f64) -> Collider {
    let (dx, dy) = (to[0] - from[0], to[1] - from[1]);
    let length = dx.hypot(dy);
    let centre = [(from[0] + to[0]) / 2.0, (from[1] + to[1]) / 2.0];
    ColliderBuilder::cuboid((length / 2.0) as f32, (thickness / 2.0) as f32)
        .position(Pose::new(v(centre), dy.atan2(dx) as f32))
        .user_data(Tag::Obstacle as u128)
        .friction(0.3)
        .build()
}

/// Whether a closed outline turns the same way at every corner.
fn is_convex(points: &[Point]) -> bool {
    let n = points.len();
    let turns: Vec<f64> = (0..n)
        .map(|i| {
            let (a, b, c) = (points[i], points[(i + 1) % n], points[(i + 2) % n]);
            (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0])
        })
        .filter(|t| t.abs() > 1e-12)
        .collect();
    turns.iter().all(|t| *t > 0.0) || turns.iter().all(|t| *t < 0.0)
}

fn polygon(points: &[Point]) -> Option<Collider> {
    let vertices: Vec<Vector> = points.iter().map(|p| v(*p)).collect();
    // A convex outline is one shape; a concave one is cut into triangles by ear clipping, which,
    // unlike parry's voxel decomposition, cannot fail on a thin or finely detailed outline.
    let hull = is_convex(points)
        .then(|| ColliderBuilder::convex_hull(&vertices))
        .flatten();
    let builder = match hull {
        Some(builder) => builder,
        None => {
            let parts: Vec<(Pose, SharedShape)> = triangulate(points)
                .into_iter()
                .map(|[a, b, c]| {
                    let shape = SharedShape::triangle(vertices[a], vertices[b], vertices[c]);
                    (Pose::IDENTITY, shape)
                })
                .collect();
            if parts.is_empty() {
                return None;
            }
            ColliderBuilder::compound(parts)
        }
    };
    Some(
        builder
            .user_data(Tag::Obstacle as u128)
            .friction(0.3)
            .build(),
    )
}

impl Scene {
    /// Builds the scene with the robot at `start` (x, y, heading); `None` names a polygon that
    /// gave no shape (a world that passed [`World::parse`] always gives one).
    pub fn new(world: &World, robot: &Robot, start: [f64; 3]) -> Result<Scene, String> {
        let mut physics = PhysicsWorld::new();
        physics.gravity = Vector::ZERO;
        let ground = physics.insert_body(RigidBodyBuilder::fixed());
        let add = |physics: &mut PhysicsWorld, c: Collider| {
            physics.insert_collider(c, Some(ground));
        };
        let [x0, y0, x1, y1] = world.bounds;
        let t = 0.2;
        for (a, b) in [
            ([x0 - t / 2.0, y0 - t / 2.0], [x1 + t / 2.0, y0 - t / 2.0]),
            ([x1 + t / 2.0, y0 - t / 2.0], [x1 + t / 2.0, y1 + t / 2.0]),
            ([x1 + t / 2.0, y1 + t / 2.0], [x0 - t / 2.0, y1 + t / 2.0]),
            ([x0 - t / 2.0, y1 + t / 2.0], [x0 - t / 2.0, y0 - t / 2.0]),
        ] {
            add(&mut physics, slab(a, b, t));
        }
        for w in &world.walls {
            add(&mut physics, slab(w.from, w.to, w.thickness));
        }
        // Every door has its slab; an open one's is disabled, so that a door event can close it.
        let mut doors = Vec::new();
        for d in &world.doors {
            let mut c = slab(d.from, d.to, d.thickness);
            c.set_enabled(!d.open);
            doors.push(physics.insert_collider(c, Some(ground)));
        }
        for (i, p) in world.polygons.iter().enumerate() {
            let collider = polygon(&p.points)
                .ok_or_else(|| format!("polygon {} of the world has no area", i + 1))?;
            add(&mut physics, collider);
        }
        for c in &world.circles {
            add(
                &mut physics,
                ColliderBuilder::ball(c.radius as f32)
                    .translation(v(c.center))
                    .user_data(Tag::Obstacle as u128)
                    .friction(0.3)
                    .build(),
            );
        }
        let shape = match robot.shape {
            Shape::Circle(r) => ColliderBuilder::ball(r as f32),
            Shape::Box([l, w]) => ColliderBuilder::cuboid((l / 2.0) as f32, (w / 2.0) as f32),
        };
        let area = match robot.shape {
            Shape::Circle(r) => std::f64::consts::PI * r * r,
            Shape::Box([l, w]) => l * w,
        };
        let body = RigidBodyBuilder::dynamic()
            .translation(Vector::new(start[0] as f32, start[1] as f32))
            .rotation(start[2] as f32)
            .can_sleep(false)
            .ccd_enabled(true);
        let (robot_body, robot_collider) = physics.insert(
            body,
            shape
                .density((robot.mass / area) as f32)
                .friction(0.1)
                .collision_groups(ROBOT_GROUPS)
                .user_data(Tag::Robot as u128),
        );
        let mut toys = Vec::new();
        for toy in &world.toys {
            let b = RigidBodyBuilder::dynamic()
                .translation(v(toy.position))
                .linear_damping(8.0)
                .angular_damping(8.0);
            let c = ColliderBuilder::ball(toy.radius as f32)
                .density(20.0)
                .user_data(Tag::Toy as u128);
            toys.push(physics.insert(b, c));
        }
        let mut martians = Vec::new();
        for m in &world.martians {
            let b = RigidBodyBuilder::kinematic_velocity_based()
                .translation(v(m.position))
                .linvel(v(m.velocity));
            let c = ColliderBuilder::ball(0.5)
                .collision_groups(MARTIAN_GROUPS)
                .user_data(Tag::Martian as u128);
            martians.push(physics.insert(b, c).0);
        }
        let mut scene = Scene {
            physics,
            robot: robot_body,
            robot_collider,
            toys,
            martians,
            doors,
            changed: false,
            step_at_rest: false,
            resting_steps: 0,
        };
        // One step with no time passing fills the broad phase, so the first ray casts see everything.
        scene.physics.integration_parameters.dt = 0.0;
        scene.physics.step();
        Ok(scene)
    }

    /// Advances the physics by `dt` seconds. When nothing can move (the robot commanded to stand
    /// still and touching nothing, every toy asleep, every martian still, nothing placed or
    /// opened since the last step) the step is not taken: rapier would integrate zero
    /// velocities and solve no contact, and its fixed cost a step is most of a resting robot's.
    pub fn step(&mut self, dt: f64) {
        if !self.step_at_rest && self.at_rest() {
            self.resting_steps += 1;
            return;
        }
        self.physics.integration_parameters.dt = dt as f32;
        self.physics.step();
        self.changed = false;
    }

    /// Whether a step would move nothing (see [`Scene::step`]).
    fn at_rest(&self) -> bool {
        if self.changed {
            return false;
        }
        let bodies = &self.physics.bodies;
        let robot = &bodies[self.robot];
        if robot.linvel() != Vector::ZERO || robot.angvel() != 0.0 {
            return false;
        }
        if self.toys.iter().any(|(b, _)| !bodies[*b].is_sleeping()) {
            return false;
        }
        if self
            .martians
            .iter()
            .any(|b| bodies[*b].linvel() != Vector::ZERO)
        {
            return false;
        }
        !self
            .physics
            .contact_pairs_with(self.robot_collider)
            .any(|pair| pair.has_any_active_contact())
    }

    /// The robot's pose: x, y, heading.
    pub fn robot_pose(&self) -> [f64; 3] {
        let b = &self.physics.bodies[self.robot];
        let t = b.translation();
        [t.x as f64, t.y as f64, b.rotation().angle() as f64]
    }

    /// The robot's velocity: forward speed, leftward speed (robot frame), turn rate.
    pub fn robot_velocity(&self) -> [f64; 3] {
        let b = &self.physics.bodies[self.robot];
        let (lv, h) = (b.linvel(), b.rotation().angle() as f64);
        let (vx, vy) = (lv.x as f64, lv.y as f64);
        [
            vx * h.cos() + vy * h.sin(),
            -vx * h.sin() + vy * h.cos(),
            b.angvel() as f64,
        ]
    }

    /// Commands the robot's body velocity (world-frame linear, angular).
    pub fn command(&mut self, linear: [f64; 2], angular: f64) {
        let b = &mut self.physics.bodies[self.robot];
        b.set_linvel(Vector::new(linear[0] as f32, linear[1] as f32), true);
        b.set_angvel(angular as f32, true);
    }

    /// The first thing a ray from `origin` along `angle` (world frame) hits within `max`,
    /// ignoring the robot itself.
    pub fn cast(&self, origin: [f64; 2], angle: f64, max: f64) -> Option<Hit> {
        self.cast_filtered(origin, angle, max, |_, _| true)
    }

    /// Like [`Scene::cast`], but the ray passes over toys: a beacon's light stands above the
    /// floor, so a two-inch toy lying by it does not shade a photocell.
    pub fn cast_over_toys(&self, origin: [f64; 2], angle: f64, max: f64) -> Option<Hit> {
        self.cast_filtered(origin, angle, max, |_, c| {
            Tag::of(c.user_data) != Some(Tag::Toy)
        })
    }

    fn cast_filtered(
        &self,
        origin: [f64; 2],
        angle: f64,
        max: f64,
        keep: impl Fn(ColliderHandle, &Collider) -> bool,
    ) -> Option<Hit> {
        let ray = Ray::new(
            v(origin),
            Vector::new(angle.cos() as f32, angle.sin() as f32),
        );
        let filter = QueryFilter::default()
            .exclude_rigid_body(self.robot)
            .exclude_sensors()
            .predicate(&keep);
        let (handle, hit) = self
            .physics
            .cast_ray_and_get_normal(&ray, max as f32, true, filter)?;
        let tag = Tag::of(self.physics.colliders[handle].user_data).unwrap_or(Tag::Obstacle);
        Some(Hit {
            distance: hit.time_of_impact as f64,
            normal: [hit.normal.x as f64, hit.normal.y as f64],
            tag,
            collider: handle,
        })
    }

    /// Bearings (robot frame, radians) of the robot's current contacts, and their world points.
    pub fn contacts(&self) -> Vec<(f64, [f64; 2])> {
        let pose = *self.physics.bodies[self.robot].position();
        let mut out = Vec::new();
        for pair in self.physics.contact_pairs_with(self.robot_collider) {
            if !pair.has_any_active_contact() {
                continue;
            }
            let robot_first = pair.collider1 == self.robot_collider;
            for m in pair.manifolds() {
                for p in &m.points {
                    // A body resting against another keeps a gap of about 1.7 cm in rapier at
                    // this scale; anything much farther is a predicted contact, not a touch.
                    if p.dist > 0.025 {
                        continue;
                    }
                    let local = if robot_first { p.local_p1 } else { p.local_p2 };
                    let world = pose.transform_point(local);
                    out.push((
                        (local.y as f64).atan2(local.x as f64),
                        [world.x as f64, world.y as f64],
                    ));
                }
            }
        }
        out
    }

    /// The position of a toy's body.
    pub fn toy_position(&self, i: usize) -> [f64; 2] {
        let t = self.physics.bodies[self.toys[i].0].translation();
        [t.x as f64, t.y as f64]
    }

    /// Moves a toy and turns its collider on or off (a held toy has none).
    pub fn place_toy(&mut self, i: usize, at: [f64; 2], solid: bool) {
        let (b, c) = self.toys[i];
        let body = &mut self.physics.bodies[b];
        body.set_translation(Vector::new(at[0] as f32, at[1] as f32), true);
        body.set_linvel(Vector::ZERO, true);
        self.physics.colliders[c].set_enabled(solid);
        self.changed = true;
    }

    /// Opens or closes door `i` (its slab stops bodies and echoes only while closed).
    pub fn set_door(&mut self, i: usize, open: bool) {
        self.physics.colliders[self.doors[i]].set_enabled(!open);
        self.changed = true;
    }

    /// A martian's position and velocity.
    pub fn martian(&self, i: usize) -> ([f64; 2], [f64; 2]) {
        let b = &self.physics.bodies[self.martians[i]];
        let (t, lv) = (b.translation(), b.linvel());
        ([t.x as f64, t.y as f64], [lv.x as f64, lv.y as f64])
    }

    /// Sets a martian's velocity.
    pub fn steer_martian(&mut self, i: usize, velocity: [f64; 2]) {
        let b = &mut self.physics.bodies[self.martians[i]];
        b.set_linvel(Vector::new(velocity[0] as f32, velocity[1] as f32), true);
        self.changed = true;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ROBOT: &str = "[robot]\nname = \"r\"\nshape = { circle = 0.15 }\n[drive]\nkind = \"synchro\"\nspeed = \"_speed\"\nturn_rate = \"_turn\"\n";

    #[test]
    fn resting_toys_fall_asleep_so_rapier_stops_stepping_them_and_the_robot_never_does() {
        let world = World::parse(
            "[world]\nname = \"w\"\nbounds = [0.0, 0.0, 10.0, 10.0]\n[[toy]]\nposition = [5.0, 5.0]\n[[toy]]\nposition = [8.0, 2.0]\n",
            "w.toml",
        )
        .unwrap();
        let robot = Robot::parse(ROBOT, "r.toml").unwrap();
        let mut scene = Scene::new(&world, &robot, [1.0, 1.0, 0.0]).unwrap();
        for _ in 0..240 {
            scene.command([0.0, 0.0], 0.0);
            scene.step(1.0 / 60.0);
        }
        for (body, _) in &scene.toys {
            assert!(scene.physics.bodies[*body].is_sleeping());
        }
        assert!(!scene.physics.bodies[scene.robot].is_sleeping());
    }

    #[test]
    fn a_robot_standing_still_touching_nothing_is_not_stepped_and_moves_off_the_same() {
        let world = World::parse(
            "[world]\nname = \"w\"\nbounds = [0.0, 0.0, 10.0, 10.0]\n[[toy]]\nposition = [5.0, 5.0]\n",
            "w.toml",
        )
        .unwrap();
        let robot = Robot::parse(ROBOT, "r.toml").unwrap();
        let drive = |scene: &mut Scene| {
            for k in 0..600 {
                // Standing still for the first half, then driving off.
                let v = if k < 300 { 0.0 } else { 0.3 };
                scene.command([v, 0.0], 0.0);
                scene.step(1.0 / 60.0);
            }
            (scene.robot_pose(), scene.resting_steps)
        };
        let mut resting = Scene::new(&world, &robot, [1.0, 1.0, 0.0]).unwrap();
        let mut stepped = Scene::new(&world, &robot, [1.0, 1.0, 0.0]).unwrap();
        stepped.step_at_rest = true;
        let (pose, skipped) = drive(&mut resting);
        let (pose_stepped, none) = drive(&mut stepped);
        assert_eq!(none, 0);
        // Every step once the toy fell asleep, up to the start.
        assert!(skipped > 200 && skipped < 300, "{skipped}");
        assert_eq!(pose, pose_stepped);
        assert!(pose[0] > 1.5, "it drove off: {pose:?}");
    }

    #[test]
    fn a_robot_against_a_wall_or_a_door_moved_is_stepped() {
        let world = World::parse(
            "[world]\nname = \"w\"\nbounds = [0.0, 0.0, 10.0, 10.0]\n[[door]]\nname = \"d\"\nfrom = [3.0, 0.0]\nto = [3.0, 2.0]\nopen = true\n",
            "w.toml",
        )
        .unwrap();
        let robot = Robot::parse(ROBOT, "r.toml").unwrap();
        // Pressed against the bottom wall: the solver holds it, so every step runs.
        let mut scene = Scene::new(&world, &robot, [1.0, 0.16, 0.0]).unwrap();
        for _ in 0..60 {
            scene.command([0.0, -0.2], 0.0);
            scene.step(1.0 / 60.0);
        }
        assert_eq!(scene.resting_steps, 0);
        let mut scene = Scene::new(&world, &robot, [1.0, 5.0, 0.0]).unwrap();
        scene.command([0.0, 0.0], 0.0);
        scene.step(1.0 / 60.0);
        let before = scene.resting_steps;
        scene.set_door(0, false);
        scene.step(1.0 / 60.0);
        assert_eq!(
            scene.resting_steps, before,
            "a closed door reaches the broad phase"
        );
        assert!(
            scene.cast([1.0, 1.0], 0.0, 5.0).is_some(),
            "the closed door echoes"
        );
    }

    #[test]
    fn convex_outlines_are_one_convex_shape_and_concave_ones_triangles() {
        let square = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let notch = [[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [1.0, 0.5], [0.0, 2.0]];
        let convex = polygon(&square).unwrap();
        assert!(convex.shape().as_convex_polygon().is_some());
        let concave = polygon(&notch).unwrap();
        let parts = concave.shape().as_compound().unwrap().shapes();
        assert_eq!(parts.len(), 3, "five corners ear-clip into three triangles");
    }
}
