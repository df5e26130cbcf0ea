//! Lower bounds of DTW distances ([`super::dtw`]), one pair per lane, from bounding boxes:
//! a few operations per point instead of one distance per cell, so that SPD can leave out
//! the exact DTW of goals whose bound already rules them out (`spd.skip_below`).
//!
//! Why it is a bound: the warping path visits every row i of `a` in at least one cell
//! (i, j), and every cell costs d(a_i, b_j) ≥ 0, so DTW(a, b) ≥ Σ_i min_j d(a_i, b_j) ≥
//! Σ_i d(a_i, box(b)), with box(b) the axis-aligned box around b's points; likewise over the
//! columns with a's box. The larger of the two is the bound. (LB_Keogh and its relatives
//! bound a banded DTW of 1-D series; SPD's DTW is unbanded and 3-D, for which the box is the
//! cheap envelope that stays valid.)

use super::lanes::{blocks_for, f64x4, Lanes, LANES};
use super::simd::{isa, Isa};
use glam::DVec3;

/// Per lane l of `out`: a lower bound of [`super::dtw_distance_lanes`] of the same arguments
/// (the first `a_len[l]` points of lane l of `a` against the first `b_len[l]` of `b`;
/// point-major, `blocks_for(out.len())` [`Lanes`] per point). Never above the exact value
/// for finite paths; a NaN point is passed over by the boxes, so a pair whose exact
/// distance is NaN may get a finite bound (SPD treats both as "not this goal").
///
/// # Panics
///
/// If `a_len`/`b_len` are shorter than `out` or a length exceeds its path (caller bugs).
pub fn dtw_lower_bounds_lanes(
    a: &[Lanes],
    a_len: &[usize],
    b: &[Lanes],
    b_len: &[usize],
    out: &mut [f64],
) {
    match isa() {
        // SAFETY: the processor has AVX-512 F and VL, AVX2 and FMA (`isa` checked).
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => unsafe { bounds_avx512(a, a_len, b, b_len, out) },
        // SAFETY: the processor has AVX2 and FMA (`isa` checked).
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2Fma => unsafe { bounds_avx2(a, a_len, b, b_len, out) },
        _ => bounds_in(a, a_len, b, b_len, out),
    }
}

/// [`bounds_in`] compiled for AVX-512 ([`Isa::Avx512`]).
///
/// # Safety
///
/// The processor must support AVX-512 F and VL, AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
unsafe fn bounds_avx512(
    a: &[Lanes],
    a_len: &[usize],
    b: &[Lanes],
    b_len: &[usize],
    out: &mut [f64],
) {
    bounds_in(a, a_len, b, b_len, out)
}

/// [`bounds_in`] compiled for AVX2: a point's distance to a box takes a square root per
/// lane, which 256-bit registers take four at a time (the portable build spent a sixth of
/// a 128-goal SPD step here).
///
/// # Safety
///
/// The processor must support AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn bounds_avx2(a: &[Lanes], a_len: &[usize], b: &[Lanes], b_len: &[usize], out: &mut [f64]) {
    bounds_in(a, a_len, b, b_len, out)
}

#[inline(always)]
fn bounds_in(a: &[Lanes], a_len: &[usize], b: &[Lanes], b_len: &[usize], out: &mut [f64]) {
    let lanes = out.len();
    let blocks = blocks_for(lanes);
    for block in 0..blocks {
        let first = block * LANES;
        let n = LANES.min(lanes - first);
        let lengths = |len: &[usize]| {
            let mut v = [0.0; LANES];
            for (o, &l) in v.iter_mut().zip(&len[first..first + n]) {
                *o = l as f64;
            }
            f64x4::from(v)
        };
        let (na, nb) = (lengths(a_len), lengths(b_len));
        let rows = a_len[first..first + n].iter().copied().max().unwrap_or(0);
        let cols = b_len[first..first + n].iter().copied().max().unwrap_or(0);
        assert!(a.len() >= rows * blocks && b.len() >= cols * blocks);
        let point = |path: &[Lanes], i: usize| path[i * blocks + block];
        let box_a = bounding_box(|i| point(a, i), rows, na);
        let box_b = bounding_box(|i| point(b, i), cols, nb);
        let by_rows = distances_to_box(|i| point(a, i), rows, na, &box_b);
        let by_cols = distances_to_box(|j| point(b, j), cols, nb, &box_a);
        let bound = by_rows.fast_max(by_cols);
        out[first..first + n].copy_from_slice(&bound.as_array_ref()[..n]);
    }
}

/// Per lane, the smallest and largest coordinates of the first `len` points (`+∞` and `−∞`
/// for none).
#[inline(always)]
fn bounding_box(point: impl Fn(usize) -> Lanes, points: usize, len: f64x4) -> [Lanes; 2] {
    let mut lo = Lanes::splat(DVec3::INFINITY);
    let mut hi = Lanes::splat(DVec3::NEG_INFINITY);
    for i in 0..points {
        let used = len.cmp_ge(f64x4::splat((i + 1) as f64));
        let p = point(i);
        lo.x = used.blend(p.x.fast_min(lo.x), lo.x);
        lo.y = used.blend(p.y.fast_min(lo.y), lo.y);
        lo.z = used.blend(p.z.fast_min(lo.z), lo.z);
        hi.x = used.blend(p.x.fast_max(hi.x), hi.x);
        hi.y = used.blend(p.y.fast_max(hi.y), hi.y);
        hi.z = used.blend(p.z.fast_max(hi.z), hi.z);
    }
    [lo, hi]
}

/// Per lane, Σ over the first `len` points of their distance to the box (0 inside it).
#[inline(always)]
fn distances_to_box(
    point: impl Fn(usize) -> Lanes,
    points: usize,
    len: f64x4,
    [lo, hi]: &[Lanes; 2],
) -> f64x4 {
    let zero = f64x4::ZERO;
    let outside = |v: f64x4, lo: f64x4, hi: f64x4| (lo - v).fast_max(v - hi).fast_max(zero);
    let mut sum = zero;
    for i in 0..points {
        let used = len.cmp_ge(f64x4::splat((i + 1) as f64));
        let p = point(i);
        let (dx, dy, dz) = (
            outside(p.x, lo.x, hi.x),
            outside(p.y, lo.y, hi.y),
            outside(p.z, lo.z, hi.z),
        );
        let d = (dx * dx + dy * dy + dz * dz).sqrt();
        sum += used.blend(d, zero);
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::behavior::{dtw_distance_lanes, DtwLanesScratch};

    /// `paths[l]` as point-major lanes, padded by repeating each path's last point.
    fn lanes_of(paths: &[Vec<DVec3>]) -> Vec<Lanes> {
        let blocks = blocks_for(paths.len());
        let longest = paths.iter().map(Vec::len).max().unwrap_or(0);
        let mut out = vec![Lanes::default(); longest * blocks];
        for (l, p) in paths.iter().enumerate() {
            for j in 0..longest {
                let q = p.get(j).or(p.last()).copied().unwrap_or(DVec3::ZERO);
                out[j * blocks + l / LANES].set(l % LANES, q);
            }
        }
        out
    }

    /// A deterministic wiggly path of `n` points.
    fn path(n: usize, seed: u64) -> Vec<DVec3> {
        let s = seed as f64;
        (0..n)
            .map(|i| {
                let t = i as f64;
                DVec3::new(
                    (0.3 * t + s).sin() * (1.0 + 0.1 * s),
                    0.05 * t * (s - 3.0),
                    (0.7 * t * s).cos() * 0.2,
                )
            })
            .collect()
    }

    #[test]
    fn never_exceeds_the_exact_distance_and_is_tight_for_far_paths() {
        let pairs = 11;
        let a: Vec<_> = (0..pairs).map(|l| path(5 + l % 7, l as u64)).collect();
        let mut b: Vec<_> = (0..pairs).map(|l| path(3 + l % 5, 20 + l as u64)).collect();
        // One pair far apart: its bound is close to the exact distance.
        b[4] = a[4]
            .iter()
            .map(|p| *p + DVec3::new(50.0, 0.0, 0.0))
            .collect();
        let (al, bl): (Vec<_>, Vec<_>) = (
            a.iter().map(Vec::len).collect(),
            b.iter().map(Vec::len).collect(),
        );
        let (la, lb) = (lanes_of(&a), lanes_of(&b));
        let mut exact = vec![0.0; pairs];
        let mut scratch = DtwLanesScratch::with_capacity(pairs, 16);
        dtw_distance_lanes(&la, &al, &lb, &bl, &mut scratch, &mut exact);
        let mut bound = vec![0.0; pairs];
        dtw_lower_bounds_lanes(&la, &al, &lb, &bl, &mut bound);
        for l in 0..pairs {
            assert!(bound[l] >= 0.0, "lane {l}: {}", bound[l]);
            assert!(
                bound[l] <= exact[l] * (1.0 + 1e-12),
                "lane {l}: {} > {}",
                bound[l],
                exact[l]
            );
        }
        assert!(bound[4] > 0.9 * exact[4], "{} vs {}", bound[4], exact[4]);
    }

    #[test]
    fn empty_paths_bound_by_zero_or_infinity_as_the_distance_is() {
        // Lane 0: four points against none (DTW ∞); lane 1: none against none (DTW 0).
        let a = lanes_of(&[path(4, 1), Vec::new()]);
        let mut bound = [0.0; 2];
        dtw_lower_bounds_lanes(&a, &[4, 0], &a, &[0, 0], &mut bound);
        assert_eq!(bound[0], f64::INFINITY);
        assert_eq!(bound[1], 0.0);
    }
}
