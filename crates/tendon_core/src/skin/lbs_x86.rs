//! Linear blend skinning on x86-64 SIMD, four vertices per step (eight with AVX and FMA).
//!
//! Each vertex's matrices are blended column by column (one load per column), then four
//! blended vertices are transposed so that the point transform, the cofactor normal, its
//! sign and its normalisation run one vertex per lane with no horizontal operations.
//! The square root and division of the normalisation wait on a long chain, so each block
//! runs every chain first and every normalisation after: many short independent
//! iterations that the processor overlaps, instead of one long one it stalls on.
//!
//! The lane operations of a 3-vector per lane (`Soa`: products, cross and dot
//! products, the point transform, the cofactor normal and its normalisation, loads and
//! stores of packed `Vec3`s) are written once (`soa!`) and made for 128-bit registers
//! (four vertices) and 256-bit ones (eight vertices, as two sets of four in the halves);
//! only the blend of each vertex's matrices and the transposes differ between widths.
//!
//! One body, two instruction sets:
//! - `sse2` (every x86-64 CPU) performs the operations of `lbs_vertex` and `unit_or` in
//!   their order, so it gives the portable path's bits exactly;
//! - `fma` (CPUs with AVX and FMA) fuses each multiply-add, rounding once where the
//!   portable path rounds twice: at most a few units in the last place apart, and
//!   faster. Which kernel runs depends only on the CPU, so a machine's results do not
//!   depend on the number of threads.

use core::arch::x86_64::*;

use glam::{Affine3A, Vec3};

use super::VertexStream;

/// `_mm_shuffle_ps` selector: lanes `a` and `b` of the first operand, then `c` and `d` of
/// the second.
const fn sel(a: i32, b: i32, c: i32, d: i32) -> i32 {
    a | (b << 2) | (c << 4) | (d << 6)
}

/// Groups of four vertices per block (see the module notes).
const GROUPS: usize = 16;

/// `a · b + c` in two roundings.
#[inline]
#[target_feature(enable = "sse2")]
fn mul_add_sse2(a: __m128, b: __m128, c: __m128) -> __m128 {
    _mm_add_ps(_mm_mul_ps(a, b), c)
}

/// `a · b − c` in two roundings.
#[inline]
#[target_feature(enable = "sse2")]
fn mul_sub_sse2(a: __m128, b: __m128, c: __m128) -> __m128 {
    _mm_sub_ps(_mm_mul_ps(a, b), c)
}

/// `mask ? a : b` over 128 bits (mask lanes all ones or all zeros).
#[inline]
#[target_feature(enable = "sse2")]
fn select128(mask: __m128, a: __m128, b: __m128) -> __m128 {
    _mm_or_ps(_mm_and_ps(mask, a), _mm_andnot_ps(mask, b))
}

/// Four packed `Vec3`s (12 floats) as three registers: `x0 y0 z0 x1`, `y1 z1 x2 y2`,
/// `z2 x3 y3 z3`.
#[inline]
#[target_feature(enable = "sse2")]
fn load128(v: &[Vec3; 4]) -> (__m128, __m128, __m128) {
    // SAFETY: `Vec3` is `repr(C)` of three f32, so four of them are 12 contiguous
    // floats; the three unaligned loads read exactly those.
    unsafe {
        let p = v.as_ptr().cast::<f32>();
        (
            _mm_loadu_ps(p),
            _mm_loadu_ps(p.add(4)),
            _mm_loadu_ps(p.add(8)),
        )
    }
}

/// Writes [`load128`]'s three registers back as four packed `Vec3`s.
#[inline]
#[target_feature(enable = "sse2")]
fn store128(out: &mut [Vec3; 4], a: __m128, b: __m128, c: __m128) {
    // SAFETY: as in `load128`, the 48 bytes of four `Vec3`s, written once each.
    unsafe {
        let p = out.as_mut_ptr().cast::<f32>();
        _mm_storeu_ps(p, a);
        _mm_storeu_ps(p.add(4), b);
        _mm_storeu_ps(p.add(8), c);
    }
}

/// `mask ? a : b` over 256 bits (mask lanes all ones or all zeros).
#[inline]
#[target_feature(enable = "avx,fma")]
fn select256(mask: __m256, a: __m256, b: __m256) -> __m256 {
    _mm256_blendv_ps(b, a, mask)
}

/// `a < b` lane by lane over 256 bits (ordered: false for NaN), as `_mm_cmplt_ps`.
#[inline]
#[target_feature(enable = "avx,fma")]
fn lt256(a: __m256, b: __m256) -> __m256 {
    _mm256_cmp_ps::<_CMP_LT_OQ>(a, b)
}

/// `a > b` lane by lane over 256 bits (ordered), as `_mm_cmpgt_ps`.
#[inline]
#[target_feature(enable = "avx,fma")]
fn gt256(a: __m256, b: __m256) -> __m256 {
    _mm256_cmp_ps::<_CMP_GT_OQ>(a, b)
}

/// Eight packed `Vec3`s (24 floats) as [`load128`]'s registers of vertices 0–3 in the
/// low halves and of vertices 4–7 in the high halves.
#[inline]
#[target_feature(enable = "avx,fma")]
fn load256(v: &[Vec3; 8]) -> (__m256, __m256, __m256) {
    // SAFETY: eight `repr(C)` `Vec3`s are 24 contiguous floats; the six unaligned
    // 16-byte loads read exactly those.
    unsafe {
        let p = v.as_ptr().cast::<f32>();
        (
            _mm256_loadu2_m128(p.add(12), p),
            _mm256_loadu2_m128(p.add(16), p.add(4)),
            _mm256_loadu2_m128(p.add(20), p.add(8)),
        )
    }
}

/// Writes [`load256`]'s three registers back as eight packed `Vec3`s.
#[inline]
#[target_feature(enable = "avx,fma")]
fn store256(out: &mut [Vec3; 8], a: __m256, b: __m256, c: __m256) {
    // SAFETY: as in `load256`, the 96 bytes of eight `Vec3`s, written once each.
    unsafe {
        let p = out.as_mut_ptr().cast::<f32>();
        _mm256_storeu2_m128(p.add(12), p, a);
        _mm256_storeu2_m128(p.add(16), p.add(4), b);
        _mm256_storeu2_m128(p.add(20), p.add(8), c);
    }
}

/// A 3-vector per lane (`Soa`) and its operations, for one register width and
/// instruction set: `$v` registers of `$n` vertices, `$mul_add(a, b, c) = a·b + c` and
/// `$mul_sub(a, b, c) = a·b − c` (fused or not), the width's intrinsics for the rest,
/// and its helpers for selecting, testing lengths, loading and storing. Written so
/// that with separate roundings every operation matches the portable path (addition
/// is commutative, so `a·b + c` is `c + a·b`).
macro_rules! soa {
    (
        $feature:literal, $v:ty, $n:literal,
        mul: $mul:ident, add: $add:ident, mul_add: $mul_add:ident, mul_sub: $mul_sub:ident,
        and: $and:ident, xor: $xor:ident, div: $div:ident, sqrt: $sqrt:ident,
        set1: $set1:ident, zero: $zero:ident, lt: $lt:ident, gt: $gt:ident,
        movemask: $movemask:ident, all: $all:literal, shuffle: $shuffle:ident,
        select: $select:ident, load: $load:ident, store: $store:ident $(,)?
    ) => {
        /// A 3-vector per lane.
        #[derive(Clone, Copy)]
        struct Soa {
            x: $v,
            y: $v,
            z: $v,
        }

        impl Soa {
            #[inline]
            #[target_feature(enable = $feature)]
            fn mul(self, s: $v) -> Self {
                Self {
                    x: $mul(self.x, s),
                    y: $mul(self.y, s),
                    z: $mul(self.z, s),
                }
            }

            /// `self · s + o`.
            #[inline]
            #[target_feature(enable = $feature)]
            fn mul_add(self, s: $v, o: Self) -> Self {
                Self {
                    x: $mul_add(self.x, s, o.x),
                    y: $mul_add(self.y, s, o.y),
                    z: $mul_add(self.z, s, o.z),
                }
            }

            /// The formula of `Vec3A::cross`, operand for operand.
            #[inline]
            #[target_feature(enable = $feature)]
            fn cross(self, o: Self) -> Self {
                Self {
                    x: $mul_sub(self.y, o.z, $mul(o.y, self.z)),
                    y: $mul_sub(self.z, o.x, $mul(o.z, self.x)),
                    z: $mul_sub(self.x, o.y, $mul(o.x, self.y)),
                }
            }

            /// `(x·x' + y·y') + z·z'`, the order of `Vec3A::dot`.
            #[inline]
            #[target_feature(enable = $feature)]
            fn dot(self, o: Self) -> $v {
                $mul_add(self.z, o.z, $mul_add(self.y, o.y, $mul(self.x, o.x)))
            }

            /// `mask ? a : b`, lane by lane.
            #[inline]
            #[target_feature(enable = $feature)]
            fn select(mask: $v, a: Self, b: Self) -> Self {
                Self {
                    x: $select(mask, a.x, b.x),
                    y: $select(mask, a.y, b.y),
                    z: $select(mask, a.z, b.z),
                }
            }

            /// Packed `Vec3`s: the loads, then shuffles within each 128-bit lane.
            #[inline]
            #[target_feature(enable = $feature)]
            fn load(v: &[Vec3; $n]) -> Self {
                // a = x0 y0 z0 x1, b = y1 z1 x2 y2, c = z2 x3 y3 z3
                let (a, b, c) = $load(v);
                let b2c1 = $shuffle::<{ sel(2, 2, 1, 1) }>(b, c);
                let a1b0 = $shuffle::<{ sel(1, 1, 0, 0) }>(a, b);
                let b3c2 = $shuffle::<{ sel(3, 3, 2, 2) }>(b, c);
                let a2b1 = $shuffle::<{ sel(2, 2, 1, 1) }>(a, b);
                Self {
                    x: $shuffle::<{ sel(0, 3, 0, 2) }>(a, b2c1),
                    y: $shuffle::<{ sel(0, 2, 0, 2) }>(a1b0, b3c2),
                    z: $shuffle::<{ sel(0, 2, 0, 3) }>(a2b1, c),
                }
            }

            /// Writes packed `Vec3`s: [`load`](Self::load)'s shuffles undone.
            #[inline]
            #[target_feature(enable = $feature)]
            fn store(self, out: &mut [Vec3; $n]) {
                let (x, y, z) = (self.x, self.y, self.z);
                let x0y0 = $shuffle::<{ sel(0, 0, 0, 0) }>(x, y);
                let z0x1 = $shuffle::<{ sel(0, 0, 1, 1) }>(z, x);
                let y1z1 = $shuffle::<{ sel(1, 1, 1, 1) }>(y, z);
                let x2y2 = $shuffle::<{ sel(2, 2, 2, 2) }>(x, y);
                let z2x3 = $shuffle::<{ sel(2, 2, 3, 3) }>(z, x);
                let y3z3 = $shuffle::<{ sel(3, 3, 3, 3) }>(y, z);
                let a = $shuffle::<{ sel(0, 2, 0, 2) }>(x0y0, z0x1);
                let b = $shuffle::<{ sel(0, 2, 0, 2) }>(y1z1, x2y2);
                let c = $shuffle::<{ sel(0, 2, 0, 2) }>(z2x3, y3z3);
                $store(out, a, b, c);
            }

            /// `x·p.x + y·p.y + z·p.z + t`, left to right as `Affine3A::transform_point3`.
            #[inline]
            #[target_feature(enable = $feature)]
            fn transform_point(x: Self, y: Self, z: Self, t: Self, p: Self) -> Self {
                let xyz = z.mul_add(p.z, y.mul_add(p.y, x.mul(p.x)));
                Self {
                    x: $add(xyz.x, t.x),
                    y: $add(xyz.y, t.y),
                    z: $add(xyz.z, t.z),
                }
            }

            /// `cofactor_normal` and the squared length of its result.
            #[inline]
            #[target_feature(enable = $feature)]
            fn cofactor_normal(x: Self, y: Self, z: Self, n: Self) -> (Self, $v) {
                let cx = y.cross(z);
                let cy = z.cross(x);
                let cz = x.cross(y);
                // Times copysign(1, det): flipping the sign bit is the same for numbers.
                let sign = $and(x.dot(cx), $set1(-0.0));
                let r = cz.mul_add(n.z, cy.mul_add(n.y, cx.mul(n.x)));
                let flip = |v| $xor(v, sign);
                let r = Self {
                    x: flip(r.x),
                    y: flip(r.y),
                    z: flip(r.z),
                };
                (r, r.dot(r))
            }

            /// `unit_or`: `r / |r|`, or the bind normal where `r` has no usable length.
            #[inline]
            #[target_feature(enable = $feature)]
            fn unit_or(r: Self, len2: $v, n: Self) -> Self {
                let inv_len = $div($set1(1.0), $sqrt(len2));
                let finite = $lt(inv_len, $set1(f32::INFINITY));
                let usable = $and(finite, $gt(inv_len, $zero()));
                let unit = r.mul(inv_len);
                // Nearly always every lane is usable; then there is nothing to select.
                if $movemask(usable) == $all {
                    unit
                } else {
                    Self::select(usable, unit, n)
                }
            }
        }
    };
}

/// The four-wide kernel for one instruction set: `$mul_add(a, b, c) = a·b + c` and
/// `$mul_sub(a, b, c) = a·b − c` (see [`soa`]).
macro_rules! isa_kernel {
    ($isa:ident, $feature:literal, $mul_add:ident, $mul_sub:ident) => {
        mod $isa {
            use super::*;
            use glam::Vec3;

            soa!(
                $feature, __m128, 4,
                mul: _mm_mul_ps, add: _mm_add_ps, mul_add: $mul_add, mul_sub: $mul_sub,
                and: _mm_and_ps, xor: _mm_xor_ps, div: _mm_div_ps, sqrt: _mm_sqrt_ps,
                set1: _mm_set1_ps, zero: _mm_setzero_ps, lt: _mm_cmplt_ps, gt: _mm_cmpgt_ps,
                movemask: _mm_movemask_ps, all: 0b1111, shuffle: _mm_shuffle_ps,
                select: select128, load: load128, store: store128,
            );

            impl Soa {
                #[inline]
                #[target_feature(enable = $feature)]
                fn zero() -> Self {
                    let z = _mm_setzero_ps();
                    Self { x: z, y: z, z }
                }

                /// Rows `x`, `y`, `z` of four column vectors (lane 3 of each is ignored).
                #[inline]
                #[target_feature(enable = $feature)]
                fn transpose(a: __m128, b: __m128, c: __m128, d: __m128) -> Self {
                    let ab_lo = _mm_unpacklo_ps(a, b);
                    let cd_lo = _mm_unpacklo_ps(c, d);
                    let ab_hi = _mm_unpackhi_ps(a, b);
                    let cd_hi = _mm_unpackhi_ps(c, d);
                    Self {
                        x: _mm_movelh_ps(ab_lo, cd_lo),
                        y: _mm_movehl_ps(cd_lo, ab_lo),
                        z: _mm_movelh_ps(ab_hi, cd_hi),
                    }
                }
            }

            /// One vertex's blended columns `x, y, z, t`, in the order of `lbs_vertex`.
            ///
            /// # Safety
            /// Every joint index must be below the palette length.
            #[inline]
            #[target_feature(enable = $feature)]
            unsafe fn blend<const K: usize>(
                palette: &[Affine3A],
                joints: &[u16],
                weights: &[f32],
            ) -> [__m128; 4] {
                let mut c = [_mm_setzero_ps(); 4];
                for (i, (&j, &w)) in joints[..K].iter().zip(&weights[..K]).enumerate() {
                    debug_assert!((j as usize) < palette.len());
                    // SAFETY: the caller guarantees the index is in range.
                    let m = unsafe { palette.get_unchecked(j as usize) };
                    let wv = _mm_set1_ps(w);
                    let cols = [
                        m.matrix3.x_axis,
                        m.matrix3.y_axis,
                        m.matrix3.z_axis,
                        m.translation,
                    ];
                    for (acc, col) in c.iter_mut().zip(cols) {
                        *acc = if i == 0 {
                            _mm_mul_ps(col.into(), wv)
                        } else {
                            $mul_add(col.into(), wv, *acc)
                        };
                    }
                }
                c
            }

            /// Skins the first `4 · ⌊n / 4⌋` vertices, `K` influences each, and returns
            /// how many.
            ///
            /// # Safety
            /// Every joint index must be below the palette length
            /// (`SkinningJob::validate`), and the CPU must have the features this enables.
            #[target_feature(enable = $feature)]
            pub(super) unsafe fn lbs_stream4<const K: usize>(
                palette: &[Affine3A],
                s: &mut VertexStream,
            ) -> usize {
                const W: usize = 4;
                let done = s.positions.len() / W * W;
                let block = W * GROUPS;
                let blocks = s.joints[..done * K]
                    .chunks(block * K)
                    .zip(s.weights[..done * K].chunks(block * K))
                    .zip(s.positions[..done].chunks(block))
                    .zip(s.normals[..done].chunks(block))
                    .zip(s.out_positions[..done].chunks_mut(block))
                    .zip(s.out_normals[..done].chunks_mut(block));
                let mut raw = [(Soa::zero(), Soa::zero(), _mm_setzero_ps()); GROUPS];
                for (((((js, ws), ps), ns), ops), ons) in blocks {
                    let groups = js
                        .chunks_exact(W * K)
                        .zip(ws.chunks_exact(W * K))
                        .zip(ps.as_chunks::<W>().0.iter().zip(ns.as_chunks::<W>().0))
                        .zip(ops.as_chunks_mut::<W>().0.iter_mut())
                        .zip(raw.iter_mut());
                    for ((((js, ws), (ps, ns)), ops), raw) in groups {
                        // SAFETY: the caller vouches for every index.
                        let [v0, v1, v2, v3] = unsafe {
                            [
                                blend::<K>(palette, js, ws),
                                blend::<K>(palette, &js[K..], &ws[K..]),
                                blend::<K>(palette, &js[2 * K..], &ws[2 * K..]),
                                blend::<K>(palette, &js[3 * K..], &ws[3 * K..]),
                            ]
                        };
                        let x = Soa::transpose(v0[0], v1[0], v2[0], v3[0]);
                        let y = Soa::transpose(v0[1], v1[1], v2[1], v3[1]);
                        let z = Soa::transpose(v0[2], v1[2], v2[2], v3[2]);
                        let t = Soa::transpose(v0[3], v1[3], v2[3], v3[3]);
                        let n = Soa::load(ns);
                        Soa::transform_point(x, y, z, t, Soa::load(ps)).store(ops);
                        let (r, len2) = Soa::cofactor_normal(x, y, z, n);
                        *raw = (r, n, len2);
                    }
                    for (ons, &(r, n, len2)) in ons.as_chunks_mut::<W>().0.iter_mut().zip(&raw) {
                        Soa::unit_or(r, len2, n).store(ons);
                    }
                }
                done
            }
        }
    };
}

isa_kernel!(sse2, "sse2", mul_add_sse2, mul_sub_sse2);
isa_kernel!(fma, "avx,fma", _mm_fmadd_ps, _mm_fmsub_ps);

/// The fused kernel eight vertices per step, in 256-bit registers: vertex `i` of a group
/// of eight in the low half and vertex `i + 4` in the high half while blending, so the
/// in-lane transposes, loads and stores of the four-wide kernel give eight vertices per
/// lane set at once. The same operations in the same order per vertex as the four-wide
/// fused kernel, so the same bits.
mod fma8 {
    use super::*;
    use glam::Vec3;

    // Vertices 0–3 in the low halves, 4–7 in the high halves.
    soa!(
        "avx,fma", __m256, 8,
        mul: _mm256_mul_ps, add: _mm256_add_ps, mul_add: _mm256_fmadd_ps, mul_sub: _mm256_fmsub_ps,
        and: _mm256_and_ps, xor: _mm256_xor_ps, div: _mm256_div_ps, sqrt: _mm256_sqrt_ps,
        set1: _mm256_set1_ps, zero: _mm256_setzero_ps, lt: lt256, gt: gt256,
        movemask: _mm256_movemask_ps, all: 0xff, shuffle: _mm256_shuffle_ps,
        select: select256, load: load256, store: store256,
    );

    /// Four vertices' blended matrices, each as two registers `[x_axis | y_axis]` and
    /// `[z_axis | translation]`: an influence is two 32-byte loads of its joint's
    /// `Affine3A` and two fused multiply-adds by the broadcast weight. The four vertices
    /// take turns influence by influence, so eight independent sums are in flight at once
    /// instead of one vertex's chain of dependent adds; each vertex's sum is still taken
    /// in the order of the four-wide kernel's `blend` (the same bits per column).
    ///
    /// # Safety
    /// Every joint index must be below the palette length.
    #[inline]
    #[target_feature(enable = "avx,fma")]
    unsafe fn blend_columns4<const K: usize>(
        palette: &[Affine3A],
        joints: &[u16],
        weights: &[f32],
    ) -> ([__m256; 4], [__m256; 4]) {
        let mut xy = [_mm256_setzero_ps(); 4];
        let mut zt = [_mm256_setzero_ps(); 4];
        for i in 0..K {
            for v in 0..4 {
                let joint = joints[v * K + i] as usize;
                debug_assert!(joint < palette.len());
                // SAFETY: the caller guarantees the index is in range; an `Affine3A` is
                // four 16-byte columns (x, y, z axes, translation) in 64 contiguous
                // bytes, read as two 32-byte halves.
                let (c01, c23) = unsafe {
                    let m = std::ptr::from_ref(palette.get_unchecked(joint)).cast::<f32>();
                    (_mm256_loadu_ps(m), _mm256_loadu_ps(m.add(8)))
                };
                let w = _mm256_set1_ps(weights[v * K + i]);
                (xy[v], zt[v]) = if i == 0 {
                    (_mm256_mul_ps(c01, w), _mm256_mul_ps(c23, w))
                } else {
                    (
                        _mm256_fmadd_ps(c01, w, xy[v]),
                        _mm256_fmadd_ps(c23, w, zt[v]),
                    )
                };
            }
        }
        (xy, zt)
    }

    /// Eight vertices' `[u | v]` column pairs (from [`blend_columns4`]) as the columns
    /// `u` and `v` across the eight, lanes in vertex order: an 8×8 transpose that skips
    /// the columns' unused fourth rows.
    #[inline]
    #[target_feature(enable = "avx,fma")]
    fn transpose_columns(m: &[__m256; 8]) -> (Soa, Soa) {
        let t = |a: __m256, b: __m256| (_mm256_unpacklo_ps(a, b), _mm256_unpackhi_ps(a, b));
        let (t0, t1) = t(m[0], m[1]);
        let (t2, t3) = t(m[2], m[3]);
        let (t4, t5) = t(m[4], m[5]);
        let (t6, t7) = t(m[6], m[7]);
        // Rows 0, 1, 2 of vertices 0–3 (and 4–7) in each half: [r(u) | r(v)].
        let r0a = _mm256_shuffle_ps::<0x44>(t0, t2);
        let r1a = _mm256_shuffle_ps::<0xee>(t0, t2);
        let r2a = _mm256_shuffle_ps::<0x44>(t1, t3);
        let r0b = _mm256_shuffle_ps::<0x44>(t4, t6);
        let r1b = _mm256_shuffle_ps::<0xee>(t4, t6);
        let r2b = _mm256_shuffle_ps::<0x44>(t5, t7);
        let lo = |a, b| _mm256_permute2f128_ps::<0x20>(a, b);
        let hi = |a, b| _mm256_permute2f128_ps::<0x31>(a, b);
        (
            Soa {
                x: lo(r0a, r0b),
                y: lo(r1a, r1b),
                z: lo(r2a, r2b),
            },
            Soa {
                x: hi(r0a, r0b),
                y: hi(r1a, r1b),
                z: hi(r2a, r2b),
            },
        )
    }

    /// Groups of eight vertices per block (64 vertices, as the four-wide kernel): the
    /// loop over one block's groups ran a third faster than one loop over the whole stream.
    const GROUPS8: usize = GROUPS / 2;

    /// Skins the first `8 · ⌊n / 8⌋` vertices, `K` influences each, and returns how
    /// many.
    ///
    /// # Safety
    /// Every joint index must be below the palette length, and the CPU must have AVX
    /// and FMA.
    #[target_feature(enable = "avx,fma")]
    pub(super) unsafe fn lbs_stream8<const K: usize>(
        palette: &[Affine3A],
        s: &mut VertexStream,
    ) -> usize {
        const W: usize = 8;
        let done = s.positions.len() / W * W;
        let block = W * GROUPS8;
        let blocks = s.joints[..done * K]
            .chunks(block * K)
            .zip(s.weights[..done * K].chunks(block * K))
            .zip(s.positions[..done].chunks(block))
            .zip(s.normals[..done].chunks(block))
            .zip(s.out_positions[..done].chunks_mut(block))
            .zip(s.out_normals[..done].chunks_mut(block));
        for (((((js, ws), ps), ns), ops), ons) in blocks {
            let groups = js
                .chunks_exact(W * K)
                .zip(ws.chunks_exact(W * K))
                .zip(ps.as_chunks::<W>().0.iter().zip(ns.as_chunks::<W>().0))
                .zip(ops.as_chunks_mut::<W>().0.iter_mut())
                .zip(ons.as_chunks_mut::<W>().0.iter_mut());
            for ((((js, ws), (ps, ns)), ops), ons) in groups {
                // SAFETY: the caller vouches for every index.
                let ((xy0, zt0), (xy1, zt1)) = unsafe {
                    (
                        blend_columns4::<K>(palette, &js[..4 * K], &ws[..4 * K]),
                        blend_columns4::<K>(palette, &js[4 * K..], &ws[4 * K..]),
                    )
                };
                let (xy, zt) = (
                    [
                        xy0[0], xy0[1], xy0[2], xy0[3], xy1[0], xy1[1], xy1[2], xy1[3],
                    ],
                    [
                        zt0[0], zt0[1], zt0[2], zt0[3], zt1[0], zt1[1], zt1[2], zt1[3],
                    ],
                );
                let (x, y) = transpose_columns(&xy);
                let (z, t) = transpose_columns(&zt);
                let n = Soa::load(ns);
                Soa::transform_point(x, y, z, t, Soa::load(ps)).store(ops);
                let (r, len2) = Soa::cofactor_normal(x, y, z, n);
                Soa::unit_or(r, len2, n).store(ons);
            }
        }
        done
    }
}

/// Whether this CPU runs the fused kernel.
fn has_fma() -> bool {
    std::arch::is_x86_feature_detected!("avx") && std::arch::is_x86_feature_detected!("fma")
}

/// Skins a prefix of the stream, `K` influences per vertex, with the best kernel the CPU
/// runs, and returns how many vertices it did (the rest is fewer than four).
///
/// # Safety
/// Every joint index must be below the palette length (`SkinningJob::validate`).
pub(super) unsafe fn lbs_prefix<const K: usize>(
    palette: &[Affine3A],
    s: &mut VertexStream,
) -> usize {
    if has_fma() {
        // SAFETY: AVX and FMA were detected; the caller vouches for the indices. Eight
        // at a time, then four (the same bits either way).
        unsafe {
            let eights = fma8::lbs_stream8::<K>(palette, s);
            eights + fma::lbs_stream4::<K>(palette, &mut s.reborrow().skip(eights, K))
        }
    } else {
        // SAFETY: SSE2 is part of every x86-64 CPU; the caller vouches for the indices.
        unsafe { sse2::lbs_stream4::<K>(palette, s) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skin::{PackedInfluences, lbs_stream};
    use glam::{Quat, Vec3};

    /// A palette with rotations, scales, a mirror, a singular and a zero matrix, and
    /// vertices whose influences hit all of them (some with no weight at all).
    fn case(k: usize, n: usize) -> (Vec<Affine3A>, PackedInfluences, Vec<Vec3>, Vec<Vec3>) {
        let mut seed = 7u32;
        let mut next = move || {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (seed >> 8) as f32 / (1 << 24) as f32
        };
        let mut palette: Vec<Affine3A> = (0..12)
            .map(|i| {
                Affine3A::from_scale_rotation_translation(
                    Vec3::splat(0.5 + i as f32 * 0.1),
                    Quat::from_euler(glam::EulerRot::XYZ, i as f32, 0.3 * i as f32, 1.0),
                    Vec3::new(i as f32, -1.0, 0.5),
                )
            })
            .collect();
        palette.push(Affine3A::from_scale(Vec3::new(-1.0, 1.0, 1.0)));
        palette.push(Affine3A::from_scale(Vec3::new(1.0, 0.0, 1.0)));
        palette.push(Affine3A::ZERO);
        let joints: Vec<u16> = (0..n * k).map(|_| (next() * 15.0) as u16 % 15).collect();
        let weights: Vec<f32> = (0..n * k)
            .map(|i| if (i / k) % 9 == 4 { 0.0 } else { next() })
            .collect();
        let influences = PackedInfluences::from_raw(k, joints, weights).unwrap();
        let v3 = |f: &mut dyn FnMut() -> f32| Vec3::new(f() - 0.5, f() - 0.5, f() - 0.5);
        let positions = (0..n).map(|_| v3(&mut next) * 4.0).collect();
        let normals = (0..n)
            .map(|_| v3(&mut next).normalize_or(Vec3::Z))
            .collect();
        (palette, influences, positions, normals)
    }

    fn run(
        kernel: unsafe fn(&[Affine3A], &mut VertexStream) -> usize,
        portable: bool,
        k: usize,
    ) -> (Vec<Vec3>, Vec<Vec3>) {
        let n = 203;
        let (palette, inf, p, nrm) = case(k, n);
        let (mut op, mut on) = (vec![Vec3::NAN; n], vec![Vec3::NAN; n]);
        let mut s = VertexStream {
            joints: inf.joints(),
            weights: inf.weights(),
            positions: &p,
            normals: &nrm,
            out_positions: &mut op,
            out_normals: &mut on,
        };
        let done = if portable {
            0
        } else {
            // SAFETY: `from_raw` keeps indices below 15, the palette length; callers
            // check the CPU features first.
            let done = unsafe { kernel(&palette, &mut s) };
            assert_eq!(done, n / 4 * 4);
            done
        };
        lbs_stream(&palette, k, s.skip(done, k));
        (op, on)
    }

    fn sse2_kernel<const K: usize>(p: &[Affine3A], s: &mut VertexStream) -> usize {
        // SAFETY: SSE2 is baseline; the caller's indices are in range.
        unsafe { sse2::lbs_stream4::<K>(p, s) }
    }

    unsafe fn fma_kernel<const K: usize>(p: &[Affine3A], s: &mut VertexStream) -> usize {
        // SAFETY: the caller checked `has_fma`.
        unsafe { fma::lbs_stream4::<K>(p, s) }
    }

    #[test]
    fn sse2_kernel_matches_the_portable_path_bit_for_bit() {
        for (k, kernel) in [
            (
                1,
                sse2_kernel::<1> as unsafe fn(&[Affine3A], &mut VertexStream) -> usize,
            ),
            (3, sse2_kernel::<3>),
            (4, sse2_kernel::<4>),
            (8, sse2_kernel::<8>),
        ] {
            let (p, n) = run(kernel, false, k);
            let (rp, rn) = run(kernel, true, k);
            for v in 0..p.len() {
                assert_eq!(
                    p[v].to_array().map(f32::to_bits),
                    rp[v].to_array().map(f32::to_bits),
                    "k {k} v {v}"
                );
                assert_eq!(
                    n[v].to_array().map(f32::to_bits),
                    rn[v].to_array().map(f32::to_bits),
                    "k {k} v {v}"
                );
            }
        }
    }

    unsafe fn fma8_kernel<const K: usize>(p: &[Affine3A], s: &mut VertexStream) -> usize {
        // SAFETY: the caller checked `has_fma`.
        unsafe { fma8::lbs_stream8::<K>(p, s) }
    }

    #[test]
    fn eight_wide_fused_kernel_gives_the_four_wide_ones_bits() {
        if !has_fma() {
            println!("skipped: this CPU has no FMA, so the fused kernels never run here");
            return;
        }
        type Kernel = unsafe fn(&[Affine3A], &mut VertexStream) -> usize;
        for (k, eight, four) in [
            (1, fma8_kernel::<1> as Kernel, fma_kernel::<1> as Kernel),
            (3, fma8_kernel::<3>, fma_kernel::<3>),
            (4, fma8_kernel::<4>, fma_kernel::<4>),
            (8, fma8_kernel::<8>, fma_kernel::<8>),
        ] {
            let n = 203;
            let (palette, inf, p, nrm) = case(k, n);
            let skinned = |kernel: Kernel| {
                let (mut op, mut on) = (vec![Vec3::NAN; n], vec![Vec3::NAN; n]);
                let mut s = VertexStream {
                    joints: inf.joints(),
                    weights: inf.weights(),
                    positions: &p,
                    normals: &nrm,
                    out_positions: &mut op,
                    out_normals: &mut on,
                };
                // SAFETY: indices below 15, the palette length; FMA was detected.
                let done = unsafe { kernel(&palette, &mut s) };
                (done, op, on)
            };
            let (d8, p8, n8) = skinned(eight);
            let (d4, p4, n4) = skinned(four);
            assert_eq!((d8, d4), (n / 8 * 8, n / 4 * 4));
            let bits = |v: &[Vec3]| -> Vec<[u32; 3]> {
                v[..d8]
                    .iter()
                    .map(|x| x.to_array().map(f32::to_bits))
                    .collect()
            };
            assert_eq!(bits(&p8), bits(&p4), "positions, k {k}");
            assert_eq!(bits(&n8), bits(&n4), "normals, k {k}");
        }
    }

    #[test]
    fn fused_kernel_is_within_rounding_of_the_portable_path() {
        if !has_fma() {
            println!("skipped: this CPU has no FMA, so the fused kernel never runs here");
            return;
        }
        for (k, kernel) in [
            (
                1,
                fma_kernel::<1> as unsafe fn(&[Affine3A], &mut VertexStream) -> usize,
            ),
            (4, fma_kernel::<4>),
            (8, fma_kernel::<8>),
        ] {
            let (p, n) = run(kernel, false, k);
            let (rp, rn) = run(kernel, true, k);
            for v in 0..p.len() {
                assert!(
                    (p[v] - rp[v]).abs().max_element() <= 1e-5 * (1.0 + rp[v].abs().max_element()),
                    "k {k} v {v}: {} vs {}",
                    p[v],
                    rp[v]
                );
                // Normals of a singular blend fall back in both paths, so they agree too.
                assert!(
                    (n[v] - rn[v]).length() <= 1e-4,
                    "k {k} v {v}: {} vs {}",
                    n[v],
                    rn[v]
                );
                assert!(n[v].is_finite());
            }
        }
    }
}
