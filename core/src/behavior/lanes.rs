//! Points in structure-of-arrays form, [`LANES`] at a time, so that the hot loops over
//! goals (GMR evaluation, rollouts, DTW) run the same arithmetic on every lane and the
//! compiler turns each of them into vector instructions. A path of several goal blocks is
//! stored point-major: point j of block b at `j * blocks + b`.

use glam::DVec3;

/// Points per [`Lanes`]: four f64 fill one AVX register or two SSE2 registers.
pub const LANES: usize = 4;

/// [`LANES`] points, one coordinate per array.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Lanes {
    pub x: [f64; LANES],
    pub y: [f64; LANES],
    pub z: [f64; LANES],
}

impl Lanes {
    /// The same point in every lane.
    #[inline]
    pub fn splat(p: DVec3) -> Self {
        Self {
            x: [p.x; LANES],
            y: [p.y; LANES],
            z: [p.z; LANES],
        }
    }

    /// Lane `l` as a point.
    #[inline]
    pub fn get(&self, l: usize) -> DVec3 {
        DVec3::new(self.x[l], self.y[l], self.z[l])
    }

    /// Sets lane `l`.
    #[inline]
    pub fn set(&mut self, l: usize, p: DVec3) {
        self.x[l] = p.x;
        self.y[l] = p.y;
        self.z[l] = p.z;
    }

    /// Lane-wise `self − other`.
    #[inline]
    pub fn sub(&self, other: &Self) -> Self {
        let mut out = *self;
        for l in 0..LANES {
            out.x[l] -= other.x[l];
            out.y[l] -= other.y[l];
            out.z[l] -= other.z[l];
        }
        out
    }
}

/// Number of [`Lanes`] blocks that hold `n` points.
#[inline]
pub fn blocks_for(n: usize) -> usize {
    n.div_ceil(LANES)
}
