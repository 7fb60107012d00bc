//! Ending the wide-register state that faer's product kernels leave behind.
//!
//! faer's matrix-product micro-kernels use the full width of the vector registers (512 bits
//! on this project's machines) and return without clearing their upper halves. Until an
//! instruction clears them (VZEROUPPER), every legacy-encoded scalar floating-point
//! instruction that follows, which is most of the code a default x86-64 build emits, pays a
//! transition penalty: measured on this project's machine, `exp` and `ln_1p` ran about 30
//! times slower right after a faer product than without one, and the scalar trace recursion
//! of the builder, which runs between products, with them. (`docs/critics.md`, "The upper
//! register state".)
//!
//! A function compiled for the detected vector extension that uses a full-width register
//! ends with VZEROUPPER (the compiler inserts it before returning to code that does not
//! know the extension), so running one such function through faer's own dispatcher, pulp,
//! clears the state without `unsafe`. On other architectures it is a few scalar operations.

/// Clears the upper halves of the vector registers; call after every faer kernel whose
/// caller goes on with scalar code.
pub(crate) fn clear_upper_state() {
    pulp::Arch::new().dispatch(WideTouch);
}

/// One full-width addition, kept from being optimised away, so that the dispatched function
/// uses a wide register and therefore ends with VZEROUPPER.
struct WideTouch;

impl pulp::WithSimd for WideTouch {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) {
        let v = simd.splat_f64s(std::hint::black_box(0.0));
        std::hint::black_box(simd.add_f64s(v, v));
    }
}
