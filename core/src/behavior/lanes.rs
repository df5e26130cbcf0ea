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

/// Points in the lanes of `V`, one vector per coordinate: [`Lanes`] (four, the kernels'
/// common block) and [`Lanes8`] (eight, what the AVX-512 rollouts integrate in step). One
/// generic type, so that the lane accessors exist once for every width.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Points<V> {
    pub x: V,
    pub y: V,
    pub z: V,
}

/// [`LANES`] points, one [`f64x4`] per coordinate.
pub type Lanes = Points<f64x4>;

/// Eight points, two [`Lanes`] blocks' worth, one [`f64x8`] per coordinate. In a
/// point-major path it is stored as its two `Lanes`.
pub type Lanes8 = Points<f64x8>;

impl<V: Vector> Points<V> {
    /// The same point in every lane.
    #[inline(always)]
    pub fn splat(p: DVec3) -> Self {
        Self {
            x: V::splat(p.x),
            y: V::splat(p.y),
            z: V::splat(p.z),
        }
    }

    /// Lane `l` as a point.
    #[inline(always)]
    pub fn get(&self, l: usize) -> DVec3 {
        DVec3::new(self.x.lanes()[l], self.y.lanes()[l], self.z.lanes()[l])
    }

    /// Sets lane `l`.
    #[inline(always)]
    pub fn set(&mut self, l: usize, p: DVec3) {
        self.x.lanes_mut()[l] = p.x;
        self.y.lanes_mut()[l] = p.y;
        self.z.lanes_mut()[l] = p.z;
    }
}

impl Lanes {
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

impl<V: Vector> PointBlock for Points<V> {
    type V = V;
    const POINTS: usize = V::WIDTH;
    #[inline(always)]
    fn splat(p: DVec3) -> Self {
        Points::splat(p)
    }
    #[inline(always)]
    fn xyz(&self) -> [V; 3] {
        [self.x, self.y, self.z]
    }
    #[inline(always)]
    fn from_xyz([x, y, z]: [V; 3]) -> Self {
        Self { x, y, z }
    }
    #[inline(always)]
    fn get(&self, l: usize) -> DVec3 {
        Points::get(self, l)
    }
    #[inline(always)]
    fn set(&mut self, l: usize, p: DVec3) {
        Points::set(self, l, p)
    }
    #[inline(always)]
    fn store(&self, out: &mut [Lanes]) {
        for (i, o) in out[..V::WIDTH / LANES].iter_mut().enumerate() {
            *o = Lanes {
                x: self.x.quarter(i),
                y: self.y.quarter(i),
                z: self.z.quarter(i),
            };
        }
    }
    #[inline(always)]
    fn load(from: &[Lanes]) -> Self {
        Self {
            x: V::from_quarters(|i| from[i].x),
            y: V::from_quarters(|i| from[i].y),
            z: V::from_quarters(|i| from[i].z),
        }
    }
}
