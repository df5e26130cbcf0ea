//! Dynamic time warping distance between two paths: the sum of Euclidean distances along the
//! optimal warping path (not normalised), as the LASA/SEDS figures define DTWD and as SPD
//! (paper eq. 7) compares paths. The one implementation of the crate: the model metrics and
//! SPD's hot loop both call [`dtw_distance`].
//!
//! It is written for SPD's hot loop, allocation-free once its [`DtwScratch`] has grown: each
//! row's point distances are computed first in a loop without dependencies (which the
//! compiler vectorises), then the DP recurrence runs over plain slices without bounds checks.
//!
//! The recurrence is a chain (each cell needs its left neighbour), so one row runs at the
//! latency of min + add per cell. Several rows are therefore advanced together, column by
//! column: row r's cell j needs only row r − 1's cells j − 1 and j, so the processor overlaps
//! the chains. The operations and their order per cell are those of the textbook one-row
//! loop, so the result is bit for bit that loop's (tested below; profile and before/after
//! figures: BENCHMARKS.md, performance section, where this was `intent/dtw_kernel.rs`).

use glam::DVec3;

use super::lanes::{blocks_for, f64x4, Lanes, LANES};
use super::simd::{isa, Isa};

/// Reusable DP rows so that repeated distances (SPD, every step, every goal) allocate nothing
/// once the scratch has grown to the longest second path seen.
#[derive(Debug, Clone, Default)]
pub struct DtwScratch {
    prev: Vec<f64>,
    curr: Vec<f64>,
    /// The point distances of a block of rows, row-major.
    dist: Vec<f64>,
}

impl DtwScratch {
    /// Scratch that needs no growth for paths whose second argument has up to `len` points.
    pub fn with_capacity(len: usize) -> Self {
        Self {
            prev: Vec::with_capacity(len),
            curr: Vec::with_capacity(len),
            dist: Vec::with_capacity(ROWS * len),
        }
    }
}

#[inline]
fn min(a: f64, b: f64) -> f64 {
    if a < b {
        a
    } else {
        b
    }
}

/// Rows advanced together: four chains keep the min/add units busy; more buys little at
/// SPD's path lengths (measured in BENCHMARKS.md, performance section).
const ROWS: usize = 4;

/// Advances the DP by the `R` rows of `a_rows` (R = a_rows.len()) from `prev` (the row above)
/// into `curr` (the last of them). Per cell exactly the operations of the one-row loop, in
/// the same order. Returns whether a row ended in NaN.
#[inline(always)]
fn rows_block<const R: usize>(
    a_rows: &[DVec3],
    b: &[DVec3],
    prev: &[f64],
    curr: &mut [f64],
    dist: &mut [f64],
) -> bool {
    let m = b.len();
    let dist = &mut dist[..R * m];
    for (r, ai) in a_rows.iter().enumerate().take(R) {
        for (d, bj) in dist[r * m..(r + 1) * m].iter_mut().zip(b) {
            *d = ai.distance(*bj);
        }
    }
    let mut left = [0.0f64; R];
    let mut above = prev[0];
    for (r, l) in left.iter_mut().enumerate() {
        *l = above + dist[r * m];
        above = *l;
    }
    curr[0] = left[R - 1];
    for j in 1..m {
        // The row above: its cells j − 1 and j.
        let (mut diag, mut up) = (prev[j - 1], prev[j]);
        for (r, l) in left.iter_mut().enumerate() {
            let cell = min(min(diag, up), *l) + dist[r * m + j];
            diag = *l;
            up = cell;
            *l = cell;
        }
        curr[j] = left[R - 1];
    }
    left.iter().any(|l| l.is_nan())
}

/// DTW distance between `a` and `b`; zero when both are empty, infinite when only one is. A
/// NaN point makes the result NaN (SPD's posterior treats it as +∞) rather than being
/// skipped by a NaN-ignoring `min`, so a corrupt path can never look like a good match.
pub fn dtw_distance(a: &[DVec3], b: &[DVec3], scratch: &mut DtwScratch) -> f64 {
    if a.is_empty() || b.is_empty() {
        return if a.len() == b.len() {
            0.0
        } else {
            f64::INFINITY
        };
    }
    let m = b.len();
    let DtwScratch { prev, curr, dist } = scratch;
    prev.resize(m, 0.0);
    curr.resize(m, 0.0);
    dist.resize(ROWS * m, 0.0);
    let mut acc = 0.0;
    for (p, bj) in prev.iter_mut().zip(b) {
        acc += a[0].distance(*bj);
        *p = acc;
    }
    let mut poisoned = !acc.is_finite();
    let mut blocks = a[1..].chunks_exact(ROWS);
    for block in &mut blocks {
        poisoned |= rows_block::<ROWS>(block, b, prev, curr, dist);
        std::mem::swap(prev, curr);
    }
    for row in blocks.remainder().chunks(1) {
        poisoned |= rows_block::<1>(row, b, prev, curr, dist);
        std::mem::swap(prev, curr);
    }
    if poisoned {
        f64::NAN
    } else {
        prev[m - 1]
    }
}

/// Blocks of [`Lanes`] one [`dtw_distance_lanes`] call handles (SPD's 128 goals).
const MAX_LANE_BLOCKS: usize = 32;
/// Pairs one [`dtw_distance_lanes`] call handles.
pub const MAX_LANE_PAIRS: usize = MAX_LANE_BLOCKS * LANES;
/// Blocks the DP kernel runs side by side (16 pairs). More blocks per cell would not fit the
/// registers (each block's left and diagonal cells stay in them across the row), so a wider
/// call is run a group of blocks at a time, each gathered into a dense copy of its lanes.
const GROUP_BLOCKS: usize = 4;

/// Reusable rows for [`dtw_distance_lanes`]: one vector of cells per block per column, and
/// the gathered paths of one group of blocks when a call has more than one group.
#[derive(Debug, Clone, Default)]
pub struct DtwLanesScratch {
    prev: Vec<f64x4>,
    curr: Vec<f64x4>,
    poisoned: Vec<bool>,
    group_a: Vec<Lanes>,
    group_b: Vec<Lanes>,
}

impl DtwLanesScratch {
    /// Scratch that needs no growth for `lanes` pairs whose second paths have up to `len`
    /// points.
    pub fn with_capacity(lanes: usize, len: usize) -> Self {
        let width = blocks_for(lanes).min(GROUP_BLOCKS) * len;
        let grouped = if blocks_for(lanes) > GROUP_BLOCKS {
            GROUP_BLOCKS * len
        } else {
            0
        };
        Self {
            prev: Vec::with_capacity(width),
            curr: Vec::with_capacity(width),
            poisoned: Vec::with_capacity(lanes),
            group_a: Vec::with_capacity(grouped),
            group_b: Vec::with_capacity(grouped),
        }
    }
}

/// The first DP row, `B` blocks per column: running sums of the distances from `a0`.
#[inline(always)]
fn first_row<const B: usize>(a0: &[Lanes], b: &[Lanes], row: &mut [f64x4]) {
    let a0: &[Lanes; B] = a0.try_into().expect("B blocks");
    let mut acc = [f64x4::ZERO; B];
    for (c, q) in row.chunks_exact_mut(B).zip(b.chunks_exact(B)) {
        for (a, (p, q)) in acc.iter_mut().zip(a0.iter().zip(q)) {
            *a += p.distance(q);
        }
        c.copy_from_slice(&acc);
    }
}

/// One DP row after the first, `B` blocks per column: per cell
/// `min(min(diag, up), left) + d(a_i, b_j)` with `min` as `a < b ? a : b` (x86 `minpd`,
/// which is what the one-pair loop's `min` compiles to), so every lane is bit for bit the
/// one-pair recurrence. The point distances are computed in the same pass; they are off
/// the recurrence's critical path.
#[inline(always)]
fn next_row<const B: usize>(ai: &[Lanes], b: &[Lanes], prev: &[f64x4], curr: &mut [f64x4]) {
    let ai: &[Lanes; B] = ai.try_into().expect("B blocks");
    let mut left = [f64x4::ZERO; B];
    let mut diag = [f64x4::ZERO; B];
    for (j, ((c, up), q)) in curr
        .chunks_exact_mut(B)
        .zip(prev.chunks_exact(B))
        .zip(b.chunks_exact(B))
        .enumerate()
    {
        for k in 0..B {
            let d = ai[k].distance(&q[k]);
            let v = if j == 0 {
                up[k] + d
            } else {
                diag[k].fast_min(up[k]).fast_min(left[k]) + d
            };
            diag[k] = up[k];
            left[k] = v;
            c[k] = v;
        }
    }
}

/// The DP over `rows` rows with `B` blocks per column, calling `row_done(i, row)` after
/// each row.
#[inline(always)]
fn lanes_dp<const B: usize>(
    a: &[Lanes],
    b: &[Lanes],
    rows: usize,
    prev: &mut Vec<f64x4>,
    curr: &mut Vec<f64x4>,
    mut row_done: impl FnMut(usize, &[f64x4]),
) {
    first_row::<B>(&a[..B], b, prev);
    row_done(0, prev);
    for i in 1..rows {
        next_row::<B>(&a[i * B..(i + 1) * B], b, prev, curr);
        std::mem::swap(prev, curr);
        row_done(i, prev);
    }
}

/// DTW distances of `out.len()` pairs at once, one pair per lane: pair l is lane l of the
/// first `a_len[l]` points of `a` against lane l of the first `b_len[l]` points of `b`
/// (paths point-major, `blocks_for(out.len())` [`Lanes`] per point; points past a lane's
/// length are ignored). Each `out[l]` is bit for bit [`dtw_distance`] of that pair: the
/// same operations per cell in the same order, only run for all lanes side by side as
/// vector instructions, which is what makes SPD's per-goal DTWs cheap.
///
/// # Panics
///
/// If `a_len`/`b_len` are shorter than `out`, a length exceeds its path, or there are more
/// than [`MAX_LANE_PAIRS`] pairs (caller bugs).
pub fn dtw_distance_lanes(
    a: &[Lanes],
    a_len: &[usize],
    b: &[Lanes],
    b_len: &[usize],
    scratch: &mut DtwLanesScratch,
    out: &mut [f64],
) {
    match isa() {
        // SAFETY: the processor has AVX-512 F and VL, AVX2 and FMA (`isa` checked).
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => unsafe { dtw_lanes_avx512(a, a_len, b, b_len, scratch, out) },
        // SAFETY: the processor has AVX2 and FMA (`isa` checked).
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2Fma => unsafe { dtw_lanes_avx2(a, a_len, b, b_len, scratch, out) },
        _ => dtw_lanes_in(a, a_len, b, b_len, scratch, out),
    }
}

/// [`dtw_lanes_in`] compiled for AVX-512 ([`Isa::Avx512`]): the same operations again, with
/// twice the registers.
///
/// # Safety
///
/// The processor must support AVX-512 F and VL, AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
unsafe fn dtw_lanes_avx512(
    a: &[Lanes],
    a_len: &[usize],
    b: &[Lanes],
    b_len: &[usize],
    scratch: &mut DtwLanesScratch,
    out: &mut [f64],
) {
    dtw_lanes_in(a, a_len, b, b_len, scratch, out)
}

/// [`dtw_lanes_in`] compiled for AVX2: the same operations (no multiply-add is fused, so
/// the result is still bit for bit [`dtw_distance`]'s), on 256-bit registers.
///
/// # Safety
///
/// The processor must support AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn dtw_lanes_avx2(
    a: &[Lanes],
    a_len: &[usize],
    b: &[Lanes],
    b_len: &[usize],
    scratch: &mut DtwLanesScratch,
    out: &mut [f64],
) {
    dtw_lanes_in(a, a_len, b, b_len, scratch, out)
}

/// The body of [`dtw_distance_lanes`], inlined into the build that calls it: up to
/// [`GROUP_BLOCKS`] blocks in one pass over the DP, more a group at a time.
#[inline(always)]
fn dtw_lanes_in(
    a: &[Lanes],
    a_len: &[usize],
    b: &[Lanes],
    b_len: &[usize],
    scratch: &mut DtwLanesScratch,
    out: &mut [f64],
) {
    let lanes = out.len();
    let (a_len, b_len) = (&a_len[..lanes], &b_len[..lanes]);
    let blocks = blocks_for(lanes);
    assert!(
        blocks <= MAX_LANE_BLOCKS,
        "{lanes} pairs, at most {MAX_LANE_PAIRS}"
    );
    let rows = a_len.iter().copied().max().unwrap_or(0);
    let cols = b_len.iter().copied().max().unwrap_or(0);
    assert!(a.len() >= rows * blocks && b.len() >= cols * blocks);
    if blocks <= GROUP_BLOCKS {
        return dtw_lanes_group(a, a_len, rows, b, b_len, cols, scratch, out);
    }
    let mut group_a = std::mem::take(&mut scratch.group_a);
    let mut group_b = std::mem::take(&mut scratch.group_b);
    let pairs = GROUP_BLOCKS * LANES;
    for (g, out) in out.chunks_mut(pairs).enumerate() {
        let first = g * GROUP_BLOCKS;
        let width = blocks_for(out.len());
        let (a_len, b_len) = (&a_len[g * pairs..], &b_len[g * pairs..]);
        let (a_len, b_len) = (&a_len[..out.len()], &b_len[..out.len()]);
        let gather = |from: &[Lanes], points: usize, into: &mut Vec<Lanes>| {
            into.clear();
            for point in from.chunks_exact(blocks).take(points) {
                into.extend_from_slice(&point[first..first + width]);
            }
        };
        let rows = a_len.iter().copied().max().unwrap_or(0);
        let cols = b_len.iter().copied().max().unwrap_or(0);
        gather(a, rows, &mut group_a);
        gather(b, cols, &mut group_b);
        dtw_lanes_group(&group_a, a_len, rows, &group_b, b_len, cols, scratch, out);
    }
    scratch.group_a = group_a;
    scratch.group_b = group_b;
}

/// [`dtw_lanes_in`] for at most [`GROUP_BLOCKS`] blocks, laid out densely; `rows` and
/// `cols` are the longest of `a_len` and `b_len`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn dtw_lanes_group(
    a: &[Lanes],
    a_len: &[usize],
    rows: usize,
    b: &[Lanes],
    b_len: &[usize],
    cols: usize,
    scratch: &mut DtwLanesScratch,
    out: &mut [f64],
) {
    let lanes = out.len();
    let blocks = blocks_for(lanes);
    for (o, (&n, &m)) in out.iter_mut().zip(a_len.iter().zip(b_len)) {
        *o = if n == m { 0.0 } else { f64::INFINITY };
    }
    if rows == 0 || cols == 0 {
        return;
    }
    let DtwLanesScratch {
        prev,
        curr,
        poisoned,
        ..
    } = scratch;
    let width = cols * blocks;
    prev.resize(width, f64x4::ZERO);
    curr.resize(width, f64x4::ZERO);
    poisoned.clear();
    poisoned.resize(lanes, false);
    let b = &b[..width];
    // Per lane after each row: the last cell of its row, NaN-checked as `dtw_distance`
    // does (the first row's sum must be finite), and its result after its last row.
    let row_done = |i: usize, row: &[f64x4]| {
        for (l, ((o, p), (&n, &m))) in out
            .iter_mut()
            .zip(poisoned.iter_mut())
            .zip(a_len.iter().zip(b_len))
            .enumerate()
        {
            if i >= n || m == 0 {
                continue;
            }
            let v = row[(m - 1) * blocks + l / LANES].as_array_ref()[l % LANES];
            *p |= if i == 0 { !v.is_finite() } else { v.is_nan() };
            if i == n - 1 {
                *o = if *p { f64::NAN } else { v };
            }
        }
    };
    // Monomorphised per block count (at most GROUP_BLOCKS) so the lane loops unroll.
    match blocks {
        1 => lanes_dp::<1>(a, b, rows, prev, curr, row_done),
        2 => lanes_dp::<2>(a, b, rows, prev, curr, row_done),
        3 => lanes_dp::<3>(a, b, rows, prev, curr, row_done),
        _ => lanes_dp::<4>(a, b, rows, prev, curr, row_done),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The textbook one-row loop (what this file computed before the blocked kernel, and what
    /// `intent` had a second copy of).
    fn one_row(a: &[DVec3], b: &[DVec3]) -> f64 {
        let m = b.len();
        let mut prev: Vec<f64> = b
            .iter()
            .scan(0.0, |acc, bj| {
                *acc += a[0].distance(*bj);
                Some(*acc)
            })
            .collect();
        let mut curr = vec![0.0; m];
        for ai in &a[1..] {
            let mut left = prev[0] + ai.distance(b[0]);
            curr[0] = left;
            for j in 1..m {
                left = min(min(prev[j - 1], prev[j]), left) + ai.distance(b[j]);
                curr[j] = left;
            }
            std::mem::swap(&mut prev, &mut curr);
        }
        prev[m - 1]
    }

    #[test]
    fn equals_the_one_row_loop_bit_for_bit() {
        let path = |n: usize, f: f64| -> Vec<DVec3> {
            (0..n)
                .map(|i| {
                    let t = i as f64 * f;
                    DVec3::new(t, (3.0 * t).sin(), 0.2 * t * t)
                })
                .collect()
        };
        let mut rows = DtwScratch::default();
        for (n, m) in [
            (1, 1),
            (1, 7),
            (2, 5),
            (3, 3),
            (9, 1),
            (20, 40),
            (40, 40),
            (33, 17),
            (30, 30),
        ] {
            let a = path(n, 0.07);
            let b = path(m, 0.05);
            let fast = dtw_distance(&a, &b, &mut rows);
            assert_eq!(fast.to_bits(), one_row(&a, &b).to_bits(), "{n}x{m}");
        }
        assert_eq!(dtw_distance(&[], &[], &mut rows), 0.0);
        assert!(dtw_distance(&path(3, 0.1), &[], &mut rows).is_infinite());
        let mut bad = path(5, 0.1);
        bad[2] = DVec3::splat(f64::NAN);
        assert!(dtw_distance(&bad, &path(5, 0.1), &mut rows).is_nan());
    }

    #[test]
    fn lanes_equal_the_single_pair_distance_bit_for_bit() {
        let path = |n: usize, f: f64, phase: f64| -> Vec<DVec3> {
            (0..n)
                .map(|i| {
                    let t = i as f64 * f + phase;
                    DVec3::new(t, (3.0 * t).sin(), 0.2 * t * t)
                })
                .collect()
        };
        // Ragged lengths, an empty pair, a NaN point and an infinite one; over two blocks,
        // and over groups of blocks (one call with 16 pairs or fewer runs one group; 17,
        // 69 and 128 pairs run several, the last one partial).
        let ragged_a = [5, 30, 1, 0, 12, 7, 30];
        let ragged_b = [9, 30, 4, 0, 1, 30, 17];
        for lanes in [7, 16, 17, 69, MAX_LANE_PAIRS] {
            let a_len: Vec<usize> = (0..lanes).map(|l| ragged_a[(l * 5) % 7]).collect();
            let b_len: Vec<usize> = (0..lanes).map(|l| ragged_b[(l * 3) % 7]).collect();
            let blocks = blocks_for(lanes);
            let mut a = vec![Lanes::default(); 30 * blocks];
            let mut b = vec![Lanes::default(); 30 * blocks];
            let mut pairs = Vec::new();
            for l in 0..lanes {
                let mut pa = path(30, 0.07, l as f64 * 0.3);
                let pb = path(30, 0.05, l as f64 * 0.1);
                if l % 23 == 4 {
                    pa[3] = DVec3::splat(f64::NAN);
                }
                if l % 23 == 5 {
                    pa[2] = DVec3::new(f64::INFINITY, 0.0, 0.0);
                }
                for j in 0..30 {
                    a[j * blocks + l / LANES].set(l % LANES, pa[j]);
                    b[j * blocks + l / LANES].set(l % LANES, pb[j]);
                }
                pairs.push((pa, pb));
            }
            let mut out = vec![0.0; lanes];
            let mut s = DtwLanesScratch::default();
            dtw_distance_lanes(&a, &a_len, &b, &b_len, &mut s, &mut out);
            // The portable build (the call above takes the AVX2 one where the processor has
            // it).
            let mut portable = vec![0.0; lanes];
            dtw_lanes_in(&a, &a_len, &b, &b_len, &mut s, &mut portable);
            let mut rows = DtwScratch::default();
            for l in 0..lanes {
                let (pa, pb) = &pairs[l];
                let one = dtw_distance(&pa[..a_len[l]], &pb[..b_len[l]], &mut rows);
                assert_eq!(
                    out[l].to_bits(),
                    one.to_bits(),
                    "{lanes} pairs, lane {l}: {} vs {one}",
                    out[l]
                );
                assert_eq!(portable[l].to_bits(), one.to_bits(), "portable lane {l}");
            }
            assert!(out[4].is_nan());
        }
    }

    fn line(n: usize, step: f64, offset: f64) -> Vec<DVec3> {
        (0..n)
            .map(|i| DVec3::new(i as f64 * step, offset, 0.0))
            .collect()
    }

    #[test]
    fn identical_paths_are_zero() {
        let a = line(10, 1.0, 0.0);
        assert_eq!(dtw_distance(&a, &a, &mut DtwScratch::default()), 0.0);
    }

    #[test]
    fn resampled_path_is_cheap_and_offset_path_is_not() {
        let a = line(10, 1.0, 0.0);
        let dense = line(19, 0.5, 0.0);
        let shifted = line(10, 1.0, 2.0);
        let mut s = DtwScratch::default();
        let d_dense = dtw_distance(&a, &dense, &mut s);
        let d_shift = dtw_distance(&a, &shifted, &mut s);
        // Every point of the dense path is within 0.5 of a point of `a`.
        assert!(d_dense <= 0.5 * 19.0, "{d_dense}");
        // Each of the ≥10 warping steps costs at least the offset 2.
        assert!(d_shift >= 20.0 - 1e-12, "{d_shift}");
        assert!(d_dense < d_shift);
    }

    #[test]
    fn symmetric_and_handles_empty() {
        let a = line(5, 1.0, 0.0);
        let b: Vec<DVec3> = (0..7)
            .map(|i| DVec3::new(i as f64 * 0.7, (i as f64).sin(), 0.0))
            .collect();
        let mut s = DtwScratch::default();
        let ab = dtw_distance(&a, &b, &mut s);
        let ba = dtw_distance(&b, &a, &mut s);
        assert!((ab - ba).abs() < 1e-12);
        assert_eq!(dtw_distance(&[], &[], &mut s), 0.0);
        assert!(dtw_distance(&a, &[], &mut s).is_infinite());
    }
}
