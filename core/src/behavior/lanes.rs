//! Points in structure-of-arrays form, [`LANES`] at a time, so that the hot loops over
//! goals (GMR evaluation, rollouts, DTW) run the same arithmetic on every lane as vector
//! instructions ([`f64x4`]: two SSE2 or one AVX register, picked at run time, see
//! [`super::simd`]). A path of several goal blocks is stored point-major: point j of block
//! b at `j * blocks + b`.

pub use super::simd::f64x4;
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
