//! Points in structure-of-arrays form, [`LANES`] at a time, so that the hot loops over
//! goals (GMR evaluation, rollouts, DTW) run the same arithmetic on every lane as vector
//! instructions ([`f64x4`]: two SSE2 or one AVX register, picked at run time, see
//! [`super::simd`]). A path of several goal blocks is stored point-major: point j of block
//! b at `j * blocks + b`.

use super::simd::Vector;
pub use super::simd::{f64x4, f64x8};
use glam::DVec3;

/// Points per [`Lanes`].
pub const LANES: usize = 4;

/// [`LANES`] points, one vector per coordinate.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Lanes {
    pub x: f64x4,
    pub y: f64x4,
    pub z: f64x4,
}

impl Lanes {
    /// The same point in every lane.
    #[inline(always)]
    pub fn splat(p: DVec3) -> Self {
        Self {
            x: f64x4::splat(p.x),
            y: f64x4::splat(p.y),
            z: f64x4::splat(p.z),
        }
    }

    /// Lane `l` as a point.
    #[inline(always)]
    pub fn get(&self, l: usize) -> DVec3 {
        DVec3::new(
            self.x.as_array_ref()[l],
            self.y.as_array_ref()[l],
            self.z.as_array_ref()[l],
        )
    }

    /// Sets lane `l`.
    #[inline(always)]
    pub fn set(&mut self, l: usize, p: DVec3) {
        self.x.as_array_mut()[l] = p.x;
        self.y.as_array_mut()[l] = p.y;
        self.z.as_array_mut()[l] = p.z;
    }

    /// Lane-wise `self − other`.
    #[inline(always)]
    pub fn sub(&self, other: &Self) -> Self {
        Self {
            x: self.x - other.x,
            y: self.y - other.y,
            z: self.z - other.z,
        }
    }

    /// Lane-wise Euclidean distance, the same operations as `DVec3::distance`.
    #[inline(always)]
    pub fn distance(&self, other: &Self) -> f64x4 {
        let d = self.sub(other);
        (d.x * d.x + d.y * d.y + d.z * d.z).sqrt()
    }
}

/// Number of [`Lanes`] blocks that hold `n` points.
#[inline]
pub fn blocks_for(n: usize) -> usize {
    n.div_ceil(LANES)
}

/// Eight points, two [`Lanes`] blocks' worth, one [`f64x8`] per coordinate: what the AVX-512
/// rollouts integrate in step. In a point-major path it is stored as its two `Lanes`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Lanes8 {
    pub x: f64x8,
    pub y: f64x8,
    pub z: f64x8,
}

/// A block of points a kernel runs in step, so one rollout serves the four-lane builds
/// ([`Lanes`]) and the eight-lane one ([`Lanes8`]).
pub trait PointBlock: Copy {
    type V: Vector;
    /// Points per block, a multiple of [`LANES`].
    const POINTS: usize;
    /// The same point in every lane.
    fn splat(p: DVec3) -> Self;
    fn xyz(&self) -> [Self::V; 3];
    fn from_xyz(v: [Self::V; 3]) -> Self;
    /// Point `l`.
    fn get(&self, l: usize) -> DVec3;
    /// Sets point `l`.
    fn set(&mut self, l: usize, p: DVec3);
    /// Writes the block as `POINTS / LANES` consecutive [`Lanes`].
    fn store(&self, out: &mut [Lanes]);
    /// Reads what [`PointBlock::store`] wrote.
    fn load(from: &[Lanes]) -> Self;
}

impl PointBlock for Lanes {
    type V = f64x4;
    const POINTS: usize = LANES;
    #[inline(always)]
    fn splat(p: DVec3) -> Self {
        Lanes::splat(p)
    }
    #[inline(always)]
    fn xyz(&self) -> [f64x4; 3] {
        [self.x, self.y, self.z]
    }
    #[inline(always)]
    fn from_xyz([x, y, z]: [f64x4; 3]) -> Self {
        Self { x, y, z }
    }
    #[inline(always)]
    fn get(&self, l: usize) -> DVec3 {
        Lanes::get(self, l)
    }
    #[inline(always)]
    fn set(&mut self, l: usize, p: DVec3) {
        Lanes::set(self, l, p)
    }
    #[inline(always)]
    fn store(&self, out: &mut [Lanes]) {
        out[0] = *self;
    }
    #[inline(always)]
    fn load(from: &[Lanes]) -> Self {
        from[0]
    }
}

impl PointBlock for Lanes8 {
    type V = f64x8;
    const POINTS: usize = 2 * LANES;
    #[inline(always)]
    fn splat(p: DVec3) -> Self {
        Self {
            x: f64x8::splat(p.x),
            y: f64x8::splat(p.y),
            z: f64x8::splat(p.z),
        }
    }
    #[inline(always)]
    fn xyz(&self) -> [f64x8; 3] {
        [self.x, self.y, self.z]
    }
    #[inline(always)]
    fn from_xyz([x, y, z]: [f64x8; 3]) -> Self {
        Self { x, y, z }
    }
    #[inline(always)]
    fn get(&self, l: usize) -> DVec3 {
        DVec3::new(
            self.x.as_array_ref()[l],
            self.y.as_array_ref()[l],
            self.z.as_array_ref()[l],
        )
    }
    #[inline(always)]
    fn set(&mut self, l: usize, p: DVec3) {
        self.x.as_array_mut()[l] = p.x;
        self.y.as_array_mut()[l] = p.y;
        self.z.as_array_mut()[l] = p.z;
    }
    #[inline(always)]
    fn store(&self, out: &mut [Lanes]) {
        let ([x0, x1], [y0, y1], [z0, z1]) = (self.x.split(), self.y.split(), self.z.split());
        out[0] = Lanes {
            x: x0,
            y: y0,
            z: z0,
        };
        out[1] = Lanes {
            x: x1,
            y: y1,
            z: z1,
        };
    }
    #[inline(always)]
    fn load(from: &[Lanes]) -> Self {
        let (a, b) = (from[0], from[1]);
        Self {
            x: f64x8::join(a.x, b.x),
            y: f64x8::join(a.y, b.y),
            z: f64x8::join(a.z, b.z),
        }
    }
}
