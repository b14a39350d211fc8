//! The CPG's sine/cosine is shoal-math's (one kernel per float type): the
//! re-exports and the `Real` trait dispatch. The kernels' accuracy is tested
//! in shoal-math.

use shoal_cpg::Real;
use shoal_cpg::real::sin_cos_f32;

/// The trait methods of `f32` are the `f32` kernel (so an `f32` CPG never
/// computes its outputs in `f64`), and `f64` has shoal-math's `f64` kernel.
#[test]
fn trait_dispatch() {
    for x in [0.3f32, -2.0, 17.5, 999.0] {
        assert_eq!(x.sin_cos_fast(), sin_cos_f32(x));
        assert_eq!(x.sin_cos_native(), sin_cos_f32(x));
    }
    for x in [0.3f64, -2.0, 17.5] {
        assert_eq!(x.sin_cos_fast(), shoal_cpg::real::sin_cos_f64(x));
        assert_eq!(x.sin_cos_native(), num_traits::Float::sin_cos(x));
    }
}
