//! The inner loop of plain-Rust inference: `out += x W` for one input row, in f32 or with the
//! weights stored as f16 (half the bytes streamed from cache; the policy's rollout step is
//! bound by that stream, not by arithmetic).
//!
//! Every path computes each output as the same chain of fused multiply-adds in row order
//! (`out[j] = fma(x[i], W[i][j], out[j])`, rows with `x[i] == 0` skipped; f16 weights widen to
//! f32 exactly first), so the AVX-512, AVX2 + FMA and portable paths give bit-identical
//! results on every machine. The vector paths keep a block of outputs in registers while they
//! stream the rows.

use std::mem::MaybeUninit;

use half::f16;

/// Outputs kept in registers per pass over the rows: 8 vectors of 16 (AVX-512) or 8 (AVX2).
const BLOCK_VECTORS: usize = 8;

/// Row stride of f16 weights: rows are padded with zeros to a multiple of this, so a vector
/// load never reads past a row.
pub(crate) const HALF_ROW_ALIGN: usize = 16;

/// Rows per pass of the vector kernels: the nonzero inputs of up to this many rows are listed
/// first, so the multiply-add loop has no branch per row (after a ReLU about half the inputs
/// are zero, in a pattern that changes from step to step and defeats branch prediction).
const ROW_CHUNK: usize = 1024;

/// The indices of `chunk`'s nonzero entries (at most [`ROW_CHUNK`]), written into `index`
/// without a branch per entry.
#[inline(always)]
fn nonzero_rows<'a>(chunk: &[f32], index: &'a mut [MaybeUninit<u16>; ROW_CHUNK]) -> &'a [u16] {
    let mut n = 0;
    for (i, &xi) in chunk.iter().take(ROW_CHUNK).enumerate() {
        index[n] = MaybeUninit::new(i as u16);
        n += usize::from(xi != 0.0);
    }
    // SAFETY: entries 0..n were written above (entry n is written before n can pass it).
    unsafe { std::slice::from_raw_parts(index.as_ptr().cast::<u16>(), n) }
}

/// `out += x W` for row-major f32 `W` (`x.len()` rows of `out.len()`).
pub(crate) fn dense(x: &[f32], w: &[f32], out: &mut [f32]) {
    assert_eq!(w.len(), x.len() * out.len(), "weights of x.len() rows of out.len()");
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512f") {
        // SAFETY: the processor supports AVX-512F (checked just above); sizes asserted above.
        unsafe { dense_avx512(x, w, out) };
        return;
    }
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2")
        && std::arch::is_x86_feature_detected!("fma")
        && std::arch::is_x86_feature_detected!("f16c")
    {
        // SAFETY: the processor supports AVX2, FMA and F16C (checked just above; the kernel is
        // shared with the f16 path); sizes asserted.
        unsafe { dense_avx2(x, w, out) };
        return;
    }
    dense_portable(x, w, out);
}

/// `out += x W` for f16 `W` whose rows are `stride` apart (`stride` a multiple of
/// [`HALF_ROW_ALIGN`] and at least `out.len()`, the padding zero).
pub(crate) fn dense_half(x: &[f32], w: &[u16], stride: usize, out: &mut [f32]) {
    assert!(
        stride >= out.len() && stride.is_multiple_of(HALF_ROW_ALIGN) && w.len() == x.len() * stride,
        "f16 weights of x.len() padded rows"
    );
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512f") {
        // SAFETY: AVX-512F checked just above; sizes asserted above.
        unsafe { dense_half_avx512(x, w, stride, out) };
        return;
    }
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2")
        && std::arch::is_x86_feature_detected!("fma")
        && std::arch::is_x86_feature_detected!("f16c")
    {
        // SAFETY: AVX2, FMA and F16C checked just above; sizes asserted above.
        unsafe { dense_half_avx2(x, w, stride, out) };
        return;
    }
    dense_half_portable(x, w, stride, out);
}

/// The reference order for f32 weights.
#[inline(always)]
fn dense_portable(x: &[f32], w: &[f32], out: &mut [f32]) {
    let no = out.len();
    for (i, &xi) in x.iter().enumerate() {
        if xi == 0.0 {
            continue;
        }
        for (acc, wv) in out.iter_mut().zip(&w[i * no..(i + 1) * no]) {
            *acc = xi.mul_add(*wv, *acc);
        }
    }
}

/// The reference order for f16 weights.
fn dense_half_portable(x: &[f32], w: &[u16], stride: usize, out: &mut [f32]) {
    for (i, &xi) in x.iter().enumerate() {
        if xi == 0.0 {
            continue;
        }
        for (acc, wv) in out.iter_mut().zip(&w[i * stride..]) {
            *acc = xi.mul_add(f16::from_bits(*wv).to_f32(), *acc);
        }
    }
}

/// Rounds row-major f32 weights (`rows` x `cols`) to f16 rows padded to [`HALF_ROW_ALIGN`];
/// returns them and the stride.
pub(crate) fn to_half_rows(w: &[f32], rows: usize, cols: usize) -> (Vec<u16>, usize) {
    let stride = cols.div_ceil(HALF_ROW_ALIGN) * HALF_ROW_ALIGN;
    let mut out = vec![0u16; rows * stride];
    for (r, row) in w.chunks(cols).take(rows).enumerate() {
        for (o, &v) in out[r * stride..].iter_mut().zip(row) {
            *o = f16::from_f32(v).to_bits();
        }
    }
    (out, stride)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn dense_avx512(x: &[f32], w: &[f32], out: &mut [f32]) {
    // SAFETY: rows of `out.len()` f32 each (the caller asserted the sizes).
    unsafe { kernel_avx512::<false>(x, w.as_ptr().cast(), 4, out.len() * 4, out) }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn dense_half_avx512(x: &[f32], w: &[u16], stride: usize, out: &mut [f32]) {
    // SAFETY: padded rows of `stride` f16 each (the caller asserted the sizes).
    unsafe { kernel_avx512::<true>(x, w.as_ptr().cast(), 2, stride * 2, out) }
}

/// Generates a vector kernel: for each chunk of rows, list the nonzero inputs, then run the
/// block of `BLOCK_VECTORS` vectors of `$lanes` outputs at a time (the last one masked by
/// `$mask`, computed from the `$tail` outputs it holds), each block through `Block::$run`
/// with the vector count as a constant.
macro_rules! vector_kernel {
    ($(#[$attr:meta])* $name:ident, $lanes:expr, $run:ident, |$tail:ident| $mask:expr) => {
        $(#[$attr])*
        unsafe fn $name<const HALF: bool>(x: &[f32], w: *const u8, elem: usize, row_bytes: usize, out: &mut [f32]) {
            #[allow(unused_imports)]
            use std::arch::x86_64::*;
            const L: usize = $lanes;
            let no = out.len();
            // Uninitialised on purpose: clearing 2 KiB per layer would cost more than the list
            // saves.
            let mut index = [MaybeUninit::<u16>::uninit(); ROW_CHUNK];
            // A loop, not a closure: the body must be compiled with this function's target
            // features.
            for (c, chunk) in x.chunks(ROW_CHUNK).enumerate() {
                let rows = nonzero_rows(chunk, &mut index);
                let x = &x[c * ROW_CHUNK..];
                let mut j0 = 0;
                while j0 < no {
                    let lanes = (no - j0).min(BLOCK_VECTORS * L);
                    let vectors = lanes.div_ceil(L);
                    let $tail = lanes - (vectors - 1) * L;
                    let mask = $mask;
                    // SAFETY: outputs j0..j0 + lanes exist; each nonzero row's weights start
                    // `j0 * elem` bytes into the row and `vectors` (masked) loads stay in it.
                    unsafe {
                        let (o, wj) = (out.as_mut_ptr().add(j0), w.add(j0 * elem));
                        let b = Block { x, rows, w: wj, row_bytes, out: o, last_mask: mask };
                        match vectors {
                            1 => b.$run::<1, HALF>(),
                            2 => b.$run::<2, HALF>(),
                            3 => b.$run::<3, HALF>(),
                            4 => b.$run::<4, HALF>(),
                            5 => b.$run::<5, HALF>(),
                            6 => b.$run::<6, HALF>(),
                            7 => b.$run::<7, HALF>(),
                            _ => b.$run::<8, HALF>(),
                        }
                    }
                    j0 += lanes;
                }
            }
        }
    };
}

vector_kernel!(
    /// The AVX-512 kernel over the nonzero rows, 128 outputs (8 registers) at a time. `HALF`:
    /// the weights are f16 (rows padded to 16, so whole-vector loads stay inside a row).
    ///
    /// # Safety
    /// `w` points at `x.len()` rows of `row_bytes` bytes, each holding at least `out.len()`
    /// weights of `elem` bytes (padded to a multiple of 16 when `HALF`); AVX-512F is
    /// available.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    kernel_avx512,
    16,
    run_avx512,
    |tail| ((1u32 << tail) - 1) as u16
);

vector_kernel!(
    /// The AVX2 kernel: as [`kernel_avx512`] with 8-lane vectors, 64 outputs at a time; the
    /// last vector's lanes below `tail` take part in its masked loads and store.
    ///
    /// # Safety
    /// As [`kernel_avx512`]; AVX2, FMA and F16C are available.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma,f16c")]
    kernel_avx2,
    8,
    run_avx2,
    |tail| _mm256_cmpgt_epi32(_mm256_set1_epi32(tail as i32), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7))
);

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,f16c")]
unsafe fn dense_avx2(x: &[f32], w: &[f32], out: &mut [f32]) {
    // SAFETY: rows of `out.len()` f32 each (the caller asserted the sizes).
    unsafe { kernel_avx2::<false>(x, w.as_ptr().cast(), 4, out.len() * 4, out) }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,f16c")]
unsafe fn dense_half_avx2(x: &[f32], w: &[u16], stride: usize, out: &mut [f32]) {
    // SAFETY: padded rows of `stride` f16 each (the caller asserted the sizes).
    unsafe { kernel_avx2::<true>(x, w.as_ptr().cast(), 2, stride * 2, out) }
}

/// One block of outputs over the nonzero rows of one chunk.
#[cfg(target_arch = "x86_64")]
struct Block<'a, M> {
    /// The chunk's inputs (indexed by `rows`).
    x: &'a [f32],
    rows: &'a [u16],
    /// The block's first weight in row 0 of the chunk.
    w: *const u8,
    row_bytes: usize,
    /// The block's first output.
    out: *mut f32,
    /// Which lanes of the last vector are outputs.
    last_mask: M,
}

#[cfg(target_arch = "x86_64")]
impl Block<'_, u16> {
    /// `N` vectors of outputs, kept in registers (N is a constant, so the loops unroll).
    ///
    /// # Safety
    /// As [`kernel_avx512`], for this block.
    #[target_feature(enable = "avx512f")]
    unsafe fn run_avx512<const N: usize, const HALF: bool>(&self) {
        use std::arch::x86_64::*;
        let mask = |v: usize| if v + 1 == N { self.last_mask } else { u16::MAX };
        // SAFETY: the caller's contract; loads past the block's outputs are masked, and
        // f16 rows are padded.
        unsafe {
            let mut acc = [_mm512_setzero_ps(); N];
            for (v, a) in acc.iter_mut().enumerate() {
                *a = _mm512_maskz_loadu_ps(mask(v), self.out.add(v * 16));
            }
            for &r in self.rows {
                let i = usize::from(r);
                let xv = _mm512_set1_ps(*self.x.get_unchecked(i));
                let p = self.w.add(i * self.row_bytes);
                for (v, a) in acc.iter_mut().enumerate() {
                    let wv = if HALF {
                        _mm512_cvtph_ps(_mm256_loadu_si256(p.add(v * 32).cast()))
                    } else {
                        _mm512_maskz_loadu_ps(mask(v), p.add(v * 64).cast())
                    };
                    *a = _mm512_fmadd_ps(xv, wv, *a);
                }
            }
            for (v, a) in acc.iter().enumerate() {
                _mm512_mask_storeu_ps(self.out.add(v * 16), mask(v), *a);
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
impl Block<'_, std::arch::x86_64::__m256i> {
    /// As [`Block::run_avx512`], with 8-lane vectors.
    ///
    /// # Safety
    /// As [`kernel_avx2`], for this block.
    #[target_feature(enable = "avx2,fma,f16c")]
    unsafe fn run_avx2<const N: usize, const HALF: bool>(&self) {
        use std::arch::x86_64::*;
        // SAFETY: as in `run_avx512`; full vectors load unmasked, the last one masked.
        unsafe {
            let mut acc = [_mm256_setzero_ps(); N];
            for (v, a) in acc.iter_mut().enumerate() {
                let p = self.out.add(v * 8);
                *a = if v + 1 == N { _mm256_maskload_ps(p, self.last_mask) } else { _mm256_loadu_ps(p) };
            }
            for &r in self.rows {
                let i = usize::from(r);
                let xv = _mm256_set1_ps(*self.x.get_unchecked(i));
                let p = self.w.add(i * self.row_bytes);
                for (v, a) in acc.iter_mut().enumerate() {
                    let wv = if HALF {
                        _mm256_cvtph_ps(_mm_loadu_si128(p.add(v * 16).cast()))
                    } else if v + 1 == N {
                        _mm256_maskload_ps(p.add(v * 32).cast(), self.last_mask)
                    } else {
                        _mm256_loadu_ps(p.add(v * 32).cast())
                    };
                    *a = _mm256_fmadd_ps(xv, wv, *a);
                }
            }
            for (v, a) in acc.iter().enumerate() {
                let p = self.out.add(v * 8);
                if v + 1 == N {
                    _mm256_maskstore_ps(p, self.last_mask, *a);
                } else {
                    _mm256_storeu_ps(p, *a);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use l2d2_core::rng::Rng;

    /// (rows, columns) that fill whole register blocks, part of one, and less than a vector.
    const SHAPES: [(usize, usize); 8] =
        [(16, 128), (128, 128), (128, 7), (5, 200), (33, 1), (9, 17), (64, 130), (3, 8)];

    fn case(rng: &mut Rng, ni: usize, no: usize) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
        // Every third input zero, as after a ReLU.
        let x = (0..ni).map(|i| if i % 3 == 0 { 0.0 } else { rng.normal() as f32 }).collect();
        let w = (0..ni * no).map(|_| rng.normal() as f32).collect();
        let bias = (0..no).map(|_| rng.normal() as f32).collect();
        (x, w, bias)
    }

    fn bits(v: &[f32]) -> Vec<u32> {
        v.iter().map(|f| f.to_bits()).collect()
    }

    /// Every f32 kernel the processor offers gives the reference's bits.
    #[test]
    fn f32_kernels_match_the_reference_bit_for_bit() {
        let mut rng = Rng::new(7);
        for (ni, no) in SHAPES {
            let (x, w, bias) = case(&mut rng, ni, no);
            let mut reference = bias.clone();
            dense_portable(&x, &w, &mut reference);
            let mut chosen = bias.clone();
            dense(&x, &w, &mut chosen);
            assert_eq!(bits(&chosen), bits(&reference), "dispatch, {ni}x{no}");
            #[cfg(target_arch = "x86_64")]
            {
                if std::arch::is_x86_feature_detected!("avx512f") {
                    let mut v = bias.clone();
                    // SAFETY: AVX-512F checked just above.
                    unsafe { dense_avx512(&x, &w, &mut v) };
                    assert_eq!(bits(&v), bits(&reference), "AVX-512, {ni}x{no}");
                }
                if std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
                    && std::arch::is_x86_feature_detected!("f16c")
                {
                    let mut v = bias.clone();
                    // SAFETY: AVX2, FMA and F16C checked just above.
                    unsafe { dense_avx2(&x, &w, &mut v) };
                    assert_eq!(bits(&v), bits(&reference), "AVX2, {ni}x{no}");
                }
            }
        }
    }

    /// Every f16 kernel gives the reference's bits, and the reference is the f32 product of
    /// the rounded weights (to within the f32 rounding of the sums).
    #[test]
    fn f16_kernels_match_the_reference_bit_for_bit() {
        let mut rng = Rng::new(8);
        for (ni, no) in SHAPES {
            let (x, w, bias) = case(&mut rng, ni, no);
            let (h, stride) = to_half_rows(&w, ni, no);
            assert!(stride >= no && stride % HALF_ROW_ALIGN == 0);
            let mut reference = bias.clone();
            dense_half_portable(&x, &h, stride, &mut reference);
            let mut chosen = bias.clone();
            dense_half(&x, &h, stride, &mut chosen);
            assert_eq!(bits(&chosen), bits(&reference), "dispatch, {ni}x{no}");
            #[cfg(target_arch = "x86_64")]
            {
                if std::arch::is_x86_feature_detected!("avx512f") {
                    let mut v = bias.clone();
                    // SAFETY: AVX-512F checked just above.
                    unsafe { dense_half_avx512(&x, &h, stride, &mut v) };
                    assert_eq!(bits(&v), bits(&reference), "AVX-512, {ni}x{no}");
                }
                if std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
                    && std::arch::is_x86_feature_detected!("f16c")
                {
                    let mut v = bias.clone();
                    // SAFETY: AVX2, FMA and F16C checked just above.
                    unsafe { dense_half_avx2(&x, &h, stride, &mut v) };
                    assert_eq!(bits(&v), bits(&reference), "AVX2, {ni}x{no}");
                }
            }
            // Against full precision: f16 keeps 11 bits, so each product is within 2^-11
            // of the f32 one.
            let mut exact = bias.clone();
            dense_portable(&x, &w, &mut exact);
            for j in 0..no {
                let bound: f32 = bias[j].abs() * 1e-6
                    + x.iter().enumerate().map(|(i, xi)| (xi * w[i * no + j]).abs()).sum::<f32>() / 2048.0 * 1.01;
                assert!((reference[j] - exact[j]).abs() <= bound + 1e-6, "{ni}x{no} output {j}");
            }
        }
    }
}
