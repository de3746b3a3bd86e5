//! Triangle meshes of the primitive shapes the workcell is made of, in their own frames.

use nalgebra::{Point3, Vector3};

use l2d2_core::robot::LinkShape;
use l2d2_core::world::Shape;

/// A triangle mesh.
#[derive(Debug, Clone, Default)]
pub struct Mesh {
    /// Vertex positions.
    pub positions: Vec<Point3<f32>>,
    /// Counter-clockwise (seen from outside) triangles.
    pub triangles: Vec<[u32; 3]>,
    /// Draw both faces (open shapes such as bowls and bins).
    pub double_sided: bool,
}

impl Mesh {
    fn add(&mut self, p: Point3<f32>) -> u32 {
        self.positions.push(p);
        (self.positions.len() - 1) as u32
    }

    /// Appends another mesh moved by `offset`.
    pub fn append(&mut self, other: &Mesh, offset: Vector3<f32>) {
        let base = self.positions.len() as u32;
        self.positions.extend(other.positions.iter().map(|p| p + offset));
        self.triangles.extend(other.triangles.iter().map(|t| [t[0] + base, t[1] + base, t[2] + base]));
        self.double_sided |= other.double_sided;
    }

    /// A box with half extents `h`, centred at the origin.
    pub fn cuboid(h: Vector3<f32>) -> Self {
        let mut m = Mesh::default();
        for i in 0..8 {
            let s = |b: usize| if i & b != 0 { 1.0 } else { -1.0 };
            m.add(Point3::new(s(1) * h.x, s(2) * h.y, s(4) * h.z));
        }
        // Faces as quads (outward, counter-clockwise).
        let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
        for q in quads {
            m.triangles.push([q[0], q[1], q[2]]);
            m.triangles.push([q[0], q[2], q[3]]);
        }
        m
    }

    /// A cylinder along z from `z0` to `z1`; `caps` closes its ends.
    pub fn cylinder(radius: f32, z0: f32, z1: f32, segments: usize, caps: bool) -> Self {
        Self::tube(radius, radius, z0, z1, segments, caps)
    }

    /// A truncated cone along z (radius `r0` at `z0`, `r1` at `z1`).
    pub fn tube(r0: f32, r1: f32, z0: f32, z1: f32, segments: usize, caps: bool) -> Self {
        let mut m = Mesh::default();
        let n = segments.max(3);
        for i in 0..n {
            let a = i as f32 / n as f32 * std::f32::consts::TAU;
            let (s, c) = a.sin_cos();
            m.add(Point3::new(r0 * c, r0 * s, z0));
            m.add(Point3::new(r1 * c, r1 * s, z1));
        }
        for i in 0..n {
            let j = (i + 1) % n;
            let (a0, a1, b0, b1) = (2 * i as u32, 2 * i as u32 + 1, 2 * j as u32, 2 * j as u32 + 1);
            m.triangles.push([a0, b0, b1]);
            m.triangles.push([a0, b1, a1]);
        }
        if caps {
            let bottom = m.add(Point3::new(0.0, 0.0, z0));
            let top = m.add(Point3::new(0.0, 0.0, z1));
            for i in 0..n {
                let j = (i + 1) % n;
                m.triangles.push([bottom, 2 * j as u32, 2 * i as u32]);
                m.triangles.push([top, 2 * i as u32 + 1, 2 * j as u32 + 1]);
            }
        }
        m
    }

    /// A disc at height `z` facing +z.
    pub fn disc(radius: f32, z: f32, segments: usize) -> Self {
        let mut m = Mesh::default();
        let c = m.add(Point3::new(0.0, 0.0, z));
        let n = segments.max(3);
        for i in 0..n {
            let a = i as f32 / n as f32 * std::f32::consts::TAU;
            m.add(Point3::new(radius * a.cos(), radius * a.sin(), z));
        }
        for i in 0..n as u32 {
            m.triangles.push([c, 1 + i, 1 + (i + 1) % n as u32]);
        }
        m
    }

    /// A UV sphere.
    pub fn sphere(radius: f32, rings: usize, segments: usize) -> Self {
        let mut m = Mesh::default();
        let (nr, ns) = (rings.max(2), segments.max(3));
        for r in 0..=nr {
            let phi = r as f32 / nr as f32 * std::f32::consts::PI;
            for s in 0..ns {
                let th = s as f32 / ns as f32 * std::f32::consts::TAU;
                m.add(Point3::new(radius * phi.sin() * th.cos(), radius * phi.sin() * th.sin(), radius * phi.cos()));
            }
        }
        for r in 0..nr as u32 {
            for s in 0..ns as u32 {
                let n = ns as u32;
                let (a, b) = (r * n + s, r * n + (s + 1) % n);
                let (c, d) = ((r + 1) * n + s, (r + 1) * n + (s + 1) % n);
                m.triangles.push([a, c, d]);
                m.triangles.push([a, d, b]);
            }
        }
        m
    }

    /// The mesh of an object shape.
    pub fn of_shape(shape: &Shape) -> Self {
        match *shape {
            Shape::Box { size } => Self::cuboid(Vector3::new(size[0], size[1], size[2]).cast::<f32>() * 0.5),
            Shape::Cylinder { radius, height } => {
                Self::cylinder(radius as f32, -height as f32 * 0.5, height as f32 * 0.5, 32, true)
            }
            Shape::Sphere { radius } => Self::sphere(radius as f32, 10, 20),
            Shape::Bowl { radius, height, wall } => {
                let (r, h, w) = (radius as f32, height as f32 * 0.5, wall as f32);
                // Slightly flared outside, straight inside, a bottom, open top.
                let mut m = Self::tube(r * 0.8, r, -h, h, 40, false);
                m.append(&Self::tube(r * 0.8 - w, r - w, -h + w, h, 40, false), Vector3::zeros());
                m.append(&Self::disc(r * 0.8, -h, 40), Vector3::zeros());
                m.append(&Self::disc(r * 0.8 - w, -h + w, 40), Vector3::zeros());
                m.double_sided = true;
                m
            }
            Shape::Bin { size, wall } => {
                let (hx, hy, hz, w) = (size[0] as f32 * 0.5, size[1] as f32 * 0.5, size[2] as f32 * 0.5, wall as f32);
                let mut m = Self::cuboid(Vector3::new(hx, hy, w * 0.5));
                for v in &mut m.positions {
                    v.z -= hz - w * 0.5;
                }
                let walls = [
                    (Vector3::new(w * 0.5, hy, hz), Vector3::new(hx - w * 0.5, 0.0, 0.0)),
                    (Vector3::new(w * 0.5, hy, hz), Vector3::new(-hx + w * 0.5, 0.0, 0.0)),
                    (Vector3::new(hx, w * 0.5, hz), Vector3::new(0.0, hy - w * 0.5, 0.0)),
                    (Vector3::new(hx, w * 0.5, hz), Vector3::new(0.0, -hy + w * 0.5, 0.0)),
                ];
                for (half, at) in walls {
                    m.append(&Self::cuboid(half), at);
                }
                m
            }
            Shape::Spoon { handle_length, handle_radius, scoop_radius } => {
                let (l, hr, sr) = (handle_length as f32, handle_radius as f32, scoop_radius as f32);
                let mut m = Self::sphere(sr, 8, 16);
                // Flatten the scoop along x (its opening faces +x).
                for p in &mut m.positions {
                    p.x *= 0.45;
                }
                m.append(&Self::cylinder(hr, sr * 0.6, sr + l, 10, true), Vector3::zeros());
                m
            }
        }
    }

    /// The mesh of a URDF link solid.
    pub fn of_link_shape(shape: &LinkShape) -> Self {
        match *shape {
            LinkShape::Box { size } => Self::cuboid(Vector3::new(size[0], size[1], size[2]).cast::<f32>() * 0.5),
            LinkShape::Cylinder { radius, length } => {
                Self::cylinder(radius as f32, -length as f32 * 0.5, length as f32 * 0.5, 28, true)
            }
            LinkShape::Sphere { radius } => Self::sphere(radius as f32, 10, 20),
            LinkShape::Capsule { radius, length } => {
                let mut m = Self::cylinder(radius as f32, -length as f32 * 0.5, length as f32 * 0.5, 24, false);
                m.append(&Self::sphere(radius as f32, 8, 24), Vector3::new(0.0, 0.0, length as f32 * 0.5));
                m.append(&Self::sphere(radius as f32, 8, 24), Vector3::new(0.0, 0.0, -length as f32 * 0.5));
                m
            }
        }
    }
}
