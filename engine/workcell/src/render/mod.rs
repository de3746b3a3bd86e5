//! Camera images of the workcell: the images people draw on and the images the policy's
//! perception sees. A software rasteriser (no GPU) draws the floor, the table, the UR10's links
//! from the URDF geometry, the gripper and the task's objects in their prompt colours, with
//! flat shading, a depth buffer and drop shadows; overlays show a drawn path, keyframes and the
//! working region.

pub mod animation;
pub mod mesh;
pub mod overlay;
pub mod photo;
pub mod raster;

use nalgebra::{Matrix3, Point3, Vector3};

pub use mesh::Mesh;
pub use raster::{Canvas, Lens};

use l2d2_core::camera::Camera;
use l2d2_core::scene::{GripperGeometry, Scene};
use l2d2_core::spatial::Pose;
use l2d2_core::world::{ObjectSpec, ObjectState, Shape};
use raster::{INSTANCE_NONE, INSTANCE_ROBOT, SURFACE_RECEIVER, SURFACE_SOLID, object_instance};

/// Colours of the workcell (chosen with low saturation so colour segmenters only find the
/// task's objects).
pub mod palette {
    /// Background, top of the image.
    pub const SKY: [u8; 3] = [206, 210, 216];
    /// Background, bottom.
    pub const GROUND: [u8; 3] = [150, 153, 158];
    /// The floor under the table.
    pub const FLOOR: [u8; 3] = [128, 128, 131];
    /// Table top (light wood).
    pub const TABLE: [u8; 3] = [204, 188, 158];
    /// Table edges and legs.
    pub const TABLE_SIDE: [u8; 3] = [150, 136, 112];
    /// Arm tubes.
    pub const LINK: [u8; 3] = [206, 209, 213];
    /// Joint housings.
    pub const JOINT: [u8; 3] = [66, 74, 88];
    /// Gripper.
    pub const GRIPPER: [u8; 3] = [48, 49, 53];
    /// Bowl contents (cereal).
    pub const CONTENTS: [u8; 3] = [196, 160, 96];
}

/// What moves between frames.
#[derive(Debug, Clone, Copy)]
pub struct Pose3d<'a> {
    /// Joint angles.
    pub q: &'a [f64],
    /// Finger distance, m.
    pub gripper_opening: f64,
    /// Object specs.
    pub specs: &'a [ObjectSpec],
    /// Object states.
    pub objects: &'a [ObjectState],
}

struct Part {
    mesh: Mesh,
    color: [u8; 3],
}

/// Renders a scene from one camera. Building it prepares the meshes once; rendering a frame
/// only transforms and rasterises them.
pub struct Renderer {
    /// The camera (at the resolution it renders).
    pub camera: Camera,
    lens: Lens,
    robot: l2d2_core::robot::Robot,
    gripper: GripperGeometry,
    table_top_z: f64,
    /// Static parts in world coordinates: (mesh, colour, receives shadows).
    statics: Vec<(Mesh, [u8; 3], bool)>,
    /// Per link: solids in link coordinates.
    links: Vec<(usize, Vec<(Pose, Part)>)>,
    light: Vector3<f64>,
}

/// A rotation and translation in f32, for transforming mesh vertices.
type Transform = (Matrix3<f32>, Vector3<f32>);

fn transform(pose: &Pose) -> Transform {
    (pose.rotation.to_rotation_matrix().matrix().cast::<f32>(), pose.translation.vector.cast::<f32>())
}

impl Renderer {
    /// A renderer of `scene` from `camera`.
    pub fn new(scene: &Scene, camera: Camera) -> Self {
        let k = camera.intrinsics;
        let lens = Lens { fx: k.fx as f32, fy: k.fy as f32, cx: k.cx as f32, cy: k.cy as f32, near: 0.02 };
        let mut statics = Vec::new();
        let h = scene.table_size * 0.5;
        let table_world = |m: &Mesh| {
            let mut out = m.clone();
            let (r, t) = transform(&scene.table_pose);
            for p in &mut out.positions {
                *p = Point3::from(r * p.coords + t);
            }
            out
        };
        // Table: the top receives shadows, the rest is solid.
        let top = Mesh::cuboid(Vector3::new(h.x, h.y, 0.0005).cast::<f32>());
        let mut top_only = top.clone();
        for p in &mut top_only.positions {
            p.z += h.z as f32 - 0.0005;
        }
        statics.push((table_world(&top_only), palette::TABLE, true));
        let mut body = Mesh::cuboid(Vector3::new(h.x, h.y, h.z - 0.001).cast::<f32>());
        for p in &mut body.positions {
            p.z -= 0.001;
        }
        statics.push((table_world(&body), palette::TABLE_SIDE, false));
        let leg_h = 0.75 - h.z * 2.0;
        for (sx, sy) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
            let mut leg = Mesh::cuboid(Vector3::new(0.03, 0.03, leg_h * 0.5).cast::<f32>());
            let at = Vector3::new(sx * (h.x - 0.06), sy * (h.y - 0.06), -h.z - leg_h * 0.5).cast::<f32>();
            for p in &mut leg.positions {
                *p += at;
            }
            statics.push((table_world(&leg), palette::TABLE_SIDE, false));
        }
        let floor_z = (scene.table_top_z - 0.75) as f32;
        let c = scene.table_pose.translation.vector.cast::<f32>();
        let mut floor = Mesh::cuboid(Vector3::new(6.0, 6.0, 0.001));
        for p in &mut floor.positions {
            p.x += c.x;
            p.y += c.y;
            p.z += floor_z;
        }
        statics.push((floor, palette::FLOOR, false));

        let links = scene
            .robot
            .model
            .shaped_links()
            .map(|(i, l)| {
                let parts = l
                    .shapes
                    .iter()
                    .map(|(p, s)| {
                        // Housings sit along the link's joint axis (unrotated); tubes are turned.
                        let housing = p.rotation.angle() < 1e-6 && l.name != "base_link";
                        let color = if housing { palette::JOINT } else { palette::LINK };
                        (*p, Part { mesh: Mesh::of_link_shape(s), color })
                    })
                    .collect();
                (i, parts)
            })
            .collect();
        Self {
            camera,
            lens,
            robot: scene.robot.clone(),
            gripper: scene.gripper,
            table_top_z: scene.table_top_z,
            statics,
            links,
            light: Vector3::new(0.35, 0.55, 1.0).normalize(),
        }
    }

    /// A renderer for another camera of the same scene (meshes reused).
    pub fn with_camera(&self, camera: Camera) -> Self {
        let k = camera.intrinsics;
        Self {
            camera,
            lens: Lens { fx: k.fx as f32, fy: k.fy as f32, cx: k.cx as f32, cy: k.cy as f32, near: 0.02 },
            robot: self.robot.clone(),
            gripper: self.gripper,
            table_top_z: self.table_top_z,
            statics: self.statics.iter().map(|(m, c, s)| (m.clone(), *c, *s)).collect(),
            links: self
                .links
                .iter()
                .map(|(i, parts)| {
                    (
                        *i,
                        parts
                            .iter()
                            .map(|(p, part)| (*p, Part { mesh: part.mesh.clone(), color: part.color }))
                            .collect(),
                    )
                })
                .collect(),
            light: self.light,
        }
    }

    /// Draws one frame.
    pub fn render(&self, pose: &Pose3d) -> Canvas {
        let k = self.camera.intrinsics;
        let mut canvas = Canvas::new(k.width, k.height, palette::SKY, palette::GROUND);
        let (rc, tc) = transform(&self.camera.t_cr);
        let light_cam = rc * self.light.cast::<f32>();
        for (mesh, color, receiver) in &self.statics {
            let surface = if *receiver { SURFACE_RECEIVER } else { SURFACE_SOLID };
            self.draw(
                &mut canvas,
                mesh,
                (Matrix3::identity(), Vector3::zeros()),
                (rc, tc),
                light_cam,
                *color,
                (surface, INSTANCE_NONE),
                false,
            );
        }
        let mut casters: Vec<(&Mesh, Transform)> = Vec::new();
        let link_poses = self.robot.model.fk_all_links(pose.q);
        for (i, parts) in &self.links {
            for (local, part) in parts {
                let t = transform(&(link_poses[*i] * local));
                self.draw(
                    &mut canvas,
                    &part.mesh,
                    t,
                    (rc, tc),
                    light_cam,
                    part.color,
                    (SURFACE_SOLID, INSTANCE_ROBOT),
                    false,
                );
                casters.push((&part.mesh, t));
            }
        }
        let tcp = self.robot.fk_tcp(pose.q);
        let gripper_meshes: Vec<(Mesh, Pose)> = gripper_solids(&self.gripper, pose.gripper_opening)
            .into_iter()
            .map(|(p, h)| (Mesh::cuboid(h.cast::<f32>()), tcp * p))
            .collect();
        for (m, p) in &gripper_meshes {
            let t = transform(p);
            self.draw(&mut canvas, m, t, (rc, tc), light_cam, palette::GRIPPER, (SURFACE_SOLID, INSTANCE_ROBOT), false);
            casters.push((m, t));
        }
        let object_meshes: Vec<Mesh> = pose.specs.iter().map(|s| Mesh::of_shape(&s.shape)).collect();
        let mut extras: Vec<(Mesh, Pose, u8)> = Vec::new();
        for (k, ((spec, state), mesh)) in pose.specs.iter().zip(pose.objects).zip(&object_meshes).enumerate() {
            let t = transform(&state.pose);
            let id = object_instance(k);
            self.draw(&mut canvas, mesh, t, (rc, tc), light_cam, spec.color, (SURFACE_SOLID, id), mesh.double_sided);
            casters.push((mesh, t));
            if state.fill > 0.01 {
                match spec.shape {
                    Shape::Bowl { radius, height, wall } => {
                        let z = -height * 0.5 + wall + 0.6 * (height - wall) * state.fill;
                        let r = radius * 0.8 - wall + (radius * 0.2) * ((z + height * 0.5) / height);
                        extras.push((Mesh::disc(r as f32, z as f32, 40), state.pose, id));
                    }
                    Shape::Spoon { scoop_radius, .. } => {
                        extras.push((
                            Mesh::sphere(scoop_radius as f32 * 0.55, 6, 12),
                            state.pose * Pose::translation(scoop_radius * 0.2, 0.0, 0.0),
                            id,
                        ));
                    }
                    _ => {}
                }
            }
        }
        // The contents count as their container's pixels.
        for (m, p, id) in &extras {
            self.draw(&mut canvas, m, transform(p), (rc, tc), light_cam, palette::CONTENTS, (SURFACE_SOLID, *id), true);
        }
        // Drop shadows of the arm, gripper and objects on the table top.
        let plane = self.table_top_z as f32 + 0.0006;
        let l = self.light.cast::<f32>();
        for (mesh, (r, t)) in casters {
            for tri in &mesh.triangles {
                let v: [Vector3<f32>; 3] = std::array::from_fn(|j| {
                    let w = r * mesh.positions[tri[j] as usize].coords + t;
                    let s = ((w.z - plane) / l.z).max(0.0);
                    let on_plane = Vector3::new(w.x - l.x * s, w.y - l.y * s, plane);
                    rc * on_plane + tc
                });
                canvas.shadow_triangle(&self.lens, v);
            }
        }
        canvas.apply_shadows(0.35);
        canvas
    }

    #[allow(clippy::too_many_arguments)]
    fn draw(
        &self,
        canvas: &mut Canvas,
        mesh: &Mesh,
        (r, t): (Matrix3<f32>, Vector3<f32>),
        (rc, tc): (Matrix3<f32>, Vector3<f32>),
        light_cam: Vector3<f32>,
        color: [u8; 3],
        (surface, instance): (u8, u8),
        double_sided: bool,
    ) {
        let m = rc * r;
        let o = rc * t + tc;
        let cam: Vec<Vector3<f32>> = mesh.positions.iter().map(|p| m * p.coords + o).collect();
        let double = double_sided || mesh.double_sided;
        for tri in &mesh.triangles {
            let v = [cam[tri[0] as usize], cam[tri[1] as usize], cam[tri[2] as usize]];
            let mut n = (v[1] - v[0]).cross(&(v[2] - v[0]));
            let len = n.norm();
            if len < 1e-12 {
                continue;
            }
            n /= len;
            // Outward normals face the camera (at the origin) when n . v < 0.
            if n.dot(&v[0]) >= 0.0 {
                if !double {
                    continue;
                }
                n = -n;
            }
            let diffuse = n.dot(&light_cam).max(0.0);
            let shade = 0.42 + 0.58 * diffuse;
            let c = color.map(|x| (f32::from(x) * shade).min(255.0) as u8);
            canvas.triangle(&self.lens, v, c, surface, instance);
        }
    }
}

/// The gripper's solids in the TCP frame: (pose, half extents) of the two fingers and the palm.
pub fn gripper_solids(g: &GripperGeometry, opening: f64) -> [(Pose, Vector3<f64>); 3] {
    let x = opening * 0.5 + g.finger_thickness_m * 0.5;
    let l = g.finger_length_m;
    let finger = Vector3::new(g.finger_thickness_m * 0.5, g.finger_width_m * 0.5, l * 0.5);
    let p = g.palm_size_m;
    [
        (Pose::translation(x, 0.0, -l * 0.5), finger),
        (Pose::translation(-x, 0.0, -l * 0.5), finger),
        (Pose::translation(0.0, 0.0, -l - p[2] * 0.5), Vector3::new(p[0] * 0.5, p[1] * 0.5, p[2] * 0.5)),
    ]
}

/// A generated image for segmenter self-tests: coloured squares on grey, the prompts that
/// name them, and how many there are.
pub fn test_pattern(width: u32, height: u32) -> (image::RgbaImage, Vec<String>, usize) {
    let colours = [
        ("red cube", [205u8, 35, 35]),
        ("blue bowl", [35, 75, 205]),
        ("green bin", [40, 150, 60]),
        ("yellow block", [225, 195, 30]),
    ];
    let mut img = image::RgbaImage::from_pixel(width, height, image::Rgba([140, 142, 146, 255]));
    let side = (width.min(height) / 6).max(4);
    for (k, (_, c)) in colours.iter().enumerate() {
        let x0 = width / 8 + k as u32 * (width / 5);
        let y0 = height / 3;
        for y in y0..(y0 + side).min(height) {
            for x in x0..(x0 + side).min(width) {
                img.put_pixel(x, y, image::Rgba([c[0], c[1], c[2], 255]));
            }
        }
    }
    (img, colours.iter().map(|(p, _)| p.to_string()).collect(), colours.len())
}
