use super::*;
use l2d2_core::scene::Scene;

const CUBE: f64 = 0.05;

fn cube(name: &str) -> ObjectSpec {
    ObjectSpec {
        name: name.into(),
        prompt: format!("{name} cube"),
        shape: Shape::Box { size: [CUBE; 3] },
        color: [200, 30, 30],
        movable: true,
    }
}

fn at(x: f64, y: f64, z: f64) -> ObjectState {
    ObjectState::resting(Pose::translation(x, y, z))
}

/// Runs gravity for `seconds` with nothing claimed.
fn fall(specs: &[ObjectSpec], states: &mut [ObjectState], claimed: u64, cell: &Workcell, seconds: f64) {
    let mut speed = vec![0.0; states.len()];
    for _ in 0..(seconds / 0.01) as usize {
        settle(specs, states, &mut speed, claimed, cell, 0.01);
    }
}

fn cell() -> Workcell {
    Scene::builtin_default().workcell()
}

#[test]
fn a_cube_released_above_another_rests_on_it() {
    let c = cell();
    let top = c.table_top_z;
    let specs = [cube("red"), cube("blue")];
    // The upper cube is 1 cm off-centre: its footprint overlaps by 4 cm.
    let mut states = [at(0.0, 0.7, top + CUBE * 0.5), at(0.01, 0.7, top + 0.30)];
    fall(&specs, &mut states, 0, &c, 1.0);
    let z = states[1].pose.translation.vector.z;
    assert!((z - (top + CUBE * 1.5)).abs() < 1e-9, "upper cube at {z}, expected {}", top + CUBE * 1.5);
    assert!((states[0].pose.translation.vector.z - (top + CUBE * 0.5)).abs() < 1e-9);
}

#[test]
fn a_cube_released_beside_another_falls_to_the_table() {
    let c = cell();
    let top = c.table_top_z;
    let specs = [cube("red"), cube("blue")];
    // 4.7 cm apart: the footprints overlap by 3 mm, under the 5 mm that holds an object.
    for dx in [0.047, 0.06, 0.2] {
        let mut states = [at(0.0, 0.7, top + CUBE * 0.5), at(dx, 0.7, top + 0.30)];
        fall(&specs, &mut states, 0, &c, 1.0);
        let z = states[1].pose.translation.vector.z;
        assert!((z - (top + CUBE * 0.5)).abs() < 1e-9, "dx {dx}: cube at {z}, expected the table");
    }
}

#[test]
fn a_stack_of_three_settles_in_order_whatever_the_release_order() {
    let c = cell();
    let top = c.table_top_z;
    let specs = [cube("a"), cube("b"), cube("c")];
    // Listed top first, so the upper cubes look at supports that are still falling.
    let mut states = [at(0.0, 0.7, top + 0.50), at(0.005, 0.7, top + 0.35), at(-0.005, 0.7, top + 0.20)];
    fall(&specs, &mut states, 0, &c, 1.5);
    let zs: Vec<f64> = states.iter().map(|s| s.pose.translation.vector.z - top).collect();
    for (z, want) in zs.iter().zip([2.5 * CUBE, 1.5 * CUBE, 0.5 * CUBE]) {
        assert!((z - want).abs() < 1e-9, "stack heights {zs:?}");
    }
    // Take the middle one away: the top one falls onto the bottom one.
    states[1].held = true;
    fall(&specs, &mut states, 0, &c, 1.0);
    let z = states[0].pose.translation.vector.z - top;
    assert!((z - 1.5 * CUBE).abs() < 1e-9, "top cube at {z} after the middle one was lifted");
}

#[test]
fn a_claimed_object_stays_where_its_rule_puts_it() {
    let c = cell();
    let top = c.table_top_z;
    let specs = [cube("red")];
    let mut states = [at(0.0, 0.7, top + 0.30)];
    fall(&specs, &mut states, 1, &c, 1.0);
    assert_eq!(states[0].pose.translation.vector.z, top + 0.30);
    // Unclaimed, it falls.
    fall(&specs, &mut states, 0, &c, 1.0);
    assert!((states[0].pose.translation.vector.z - (top + CUBE * 0.5)).abs() < 1e-9);
}

#[test]
fn containers_hold_objects_on_their_floor_and_rim_and_cylinders_on_top() {
    let c = cell();
    let top = c.table_top_z;
    let bin = ObjectSpec {
        name: "bin".into(),
        prompt: "green bin".into(),
        shape: Shape::Bin { size: [0.2, 0.2, 0.08], wall: 0.01 },
        color: [30, 200, 30],
        movable: false,
    };
    let can = ObjectSpec {
        name: "can".into(),
        prompt: "red can".into(),
        shape: Shape::Cylinder { radius: 0.03, height: 0.1 },
        color: [200, 30, 30],
        movable: true,
    };
    let specs = [bin, cube("in"), cube("rim"), can, cube("on-can")];
    let mut states = [
        at(0.0, 0.7, top + 0.04),
        at(0.02, 0.7, top + 0.3),
        // Centre 1.5 cm outside the bin's wall: over the rim, not the floor.
        at(0.115, 0.7, top + 0.3),
        at(-0.3, 0.7, top + 0.05),
        at(-0.3, 0.71, top + 0.4),
    ];
    fall(&specs, &mut states, 0, &c, 1.5);
    let z = |i: usize| states[i].pose.translation.vector.z - top;
    assert!((z(1) - (0.01 + CUBE * 0.5)).abs() < 1e-9, "cube in the bin at {}", z(1));
    assert!((z(2) - (0.08 + CUBE * 0.5)).abs() < 1e-9, "cube on the rim at {}", z(2));
    assert!((z(4) - (0.1 + CUBE * 0.5)).abs() < 1e-9, "cube on the can at {}", z(4));
}

#[test]
fn spheres_support_nothing_and_turned_boxes_use_their_real_footprint() {
    let c = cell();
    let top = c.table_top_z;
    let ball = ObjectSpec {
        name: "ball".into(),
        prompt: "ball".into(),
        shape: Shape::Sphere { radius: 0.03 },
        color: [1, 2, 3],
        movable: false,
    };
    let specs = [ball, cube("cube")];
    let mut states = [at(0.0, 0.7, top + 0.03), at(0.0, 0.7, top + 0.3)];
    fall(&specs, &mut states, 0, &c, 1.0);
    // Nothing holds it up but the table (it ends inside the ball: spheres offer no surface).
    assert!((states[1].pose.translation.vector.z - (top + CUBE * 0.5)).abs() < 1e-9);

    // A long bar turned 90 degrees about z covers a point its unturned footprint would miss.
    let bar = Footprint::Rect { centre: Vector2::new(0.0, 0.0), half: Vector2::new(0.2, 0.02), yaw: 0.0 };
    let turned = Footprint::Rect {
        centre: Vector2::new(0.0, 0.0),
        half: Vector2::new(0.2, 0.02),
        yaw: std::f64::consts::FRAC_PI_2,
    };
    let probe = Footprint::Disc { centre: Vector2::new(0.0, 0.1), radius: 0.01 };
    assert!(bar.overlap(&probe) < 0.0);
    assert!((turned.overlap(&probe) - 0.03).abs() < 1e-9, "{}", turned.overlap(&probe));
    // Two squares, one turned 45 degrees, touching corner to edge.
    let a = Footprint::Rect { centre: Vector2::new(0.0, 0.0), half: Vector2::new(0.1, 0.1), yaw: 0.0 };
    let b = Footprint::Rect {
        centre: Vector2::new(0.1 + 0.1 * 2f64.sqrt() - 0.01, 0.0),
        half: Vector2::new(0.1, 0.1),
        yaw: std::f64::consts::FRAC_PI_4,
    };
    assert!((a.overlap(&b) - 0.01).abs() < 1e-9, "{}", a.overlap(&b));
}
