//! The f64 C's own sine and cosine: the runtime's libm (FreeBSD's msun, as the `libm` crate
//! ports it), the same argument reduction and kernels, so the C computes the Rust's bits.
//!
//! Why not the platform's: gcc pairs `sin` and `cos` of one argument into a call of glibc's
//! `sincos`, which clobbers every floating-point register, so everything live across it is
//! spilled and reloaded; and glibc's `sincos` took 12.8 ns a call to libm's 11.1. A static
//! function in the file costs its caller only the registers it uses (gcc's interprocedural
//! register allocation, on by default from -O2): sixth_order's tracking law, four pairs,
//! went from 119 ns a call to 99 (docs/c.md). Past |x| = 2^20 pi/2, where msun reduces the
//! argument by Payne and Hanek's method (500 lines), the helper calls the platform's `sin`
//! and `cos`, as rare a case as it is costly.

/// The helpers the source's functions call, by `<p>_sin_cos(`, `<p>_sin(` and `<p>_cos(`
/// in `source`: the pair and what it needs when any is called, each single one when it is.
/// An unused static function is a warning under -Wall, so nothing else is printed.
pub(super) fn helpers(p: &str, source: &str) -> String {
    let sin = source.contains(&format!("{p}_sin("));
    let cos = source.contains(&format!("{p}_cos("));
    if !(sin || cos || source.contains(&format!("{p}_sin_cos("))) {
        return String::new();
    }
    let mut c = pair(p);
    if sin {
        c.push_str(&format!(
            "/* sin x, as the generated Rust computes it (libm's sin has sin_cos's bits). */\nstatic double {p}_sin(double x) {{\n    double s, c;\n    {p}_sin_cos(x, &s, &c);\n    return s;\n}}\n\n"
        ));
    }
    if cos {
        c.push_str(&format!(
            "/* cos x, as the generated Rust computes it (libm's cos has sin_cos's bits). */\nstatic double {p}_cos(double x) {{\n    double s, c;\n    {p}_sin_cos(x, &s, &c);\n    return c;\n}}\n\n"
        ));
    }
    c
}

/// `<p>_sin_cos` and the kernels and the reduction it calls; `P_` stands for the prefix.
fn pair(p: &str) -> String {
    PAIR.replace("P_", &format!("{p}_"))
}

/// msun's `__sin`, `__cos`, `__rem_pio2` (below 2^20 pi/2) and `sincos`, line for line with
/// the `libm` crate's `k_sin.rs`, `k_cos.rs`, `rem_pio2.rs` and `sincos.rs`.
///
/// msun's notice, which its licence asks to be preserved, goes with the code into every file.
const PAIR: &str = r"/* sin and cos as the generated Rust computes them: the runtime's libm (FreeBSD's msun,
   k_sin.c, k_cos.c, e_rem_pio2.c and s_sincos.c, as the Rust libm crate ports them), its
   argument reduction and kernels, the same operations in the same order, so that the C and
   the Rust agree bit for bit; above |x| = 2^20 pi/2, the platform's sin and cos.
   ====================================================
   Copyright (C) 1993 by Sun Microsystems, Inc. All rights reserved.

   Developed at SunPro, a Sun Microsystems, Inc. business.
   Permission to use, copy, modify, and distribute this
   software is freely granted, provided that this notice
   is preserved.
   ==================================================== */
static unsigned int P_high_word(double x) {
    union { double d; unsigned long long u; } bits;
    bits.d = x;
    return (unsigned int)(bits.u >> 32);
}

/* sin on [-pi/4, pi/4] of x + y, y the tail of a reduced argument (iy = 0: no tail). */
static double P_k_sin(double x, double y, int iy) {
    const double s1 = -1.66666666666666324348e-01;
    const double s2 = 8.33333333332248946124e-03;
    const double s3 = -1.98412698298579493134e-04;
    const double s4 = 2.75573137070700676789e-06;
    const double s5 = -2.50507602534068634195e-08;
    const double s6 = 1.58969099521155010221e-10;
    const double z = x * x;
    const double w = z * z;
    const double r = s2 + z * (s3 + z * s4) + z * w * (s5 + z * s6);
    const double v = z * x;
    if (iy == 0) {
        return x + v * (s1 + z * r);
    }
    return x - ((z * (0.5 * y - v * r) - y) - v * s1);
}

/* cos on [-pi/4, pi/4] of x + y. */
static double P_k_cos(double x, double y) {
    const double c1 = 4.16666666666666019037e-02;
    const double c2 = -1.38888888888741095749e-03;
    const double c3 = 2.48015872894767294178e-05;
    const double c4 = -2.75573143513906633035e-07;
    const double c5 = 2.08757232129817482790e-09;
    const double c6 = -1.13596475577881948265e-11;
    const double z = x * x;
    const double w = z * z;
    const double r = z * (c1 + z * (c2 + z * c3)) + w * w * (c4 + z * (c5 + z * c6));
    const double hz = 0.5 * z;
    const double one_minus_hz = 1.0 - hz;
    return one_minus_hz + (((1.0 - one_minus_hz) - hz) + (z * r - x * y));
}

/* x - n pi/2 as y[0] + y[1], and n, for |x| < 2^20 pi/2 (rem_pio2's medium case). */
static int P_rem_pio2_medium(double x, unsigned int ix, double y[2]) {
    const double to_int = 1.5 / 2.2204460492503131e-16;
    const double inv_pio2 = 6.36619772367581382433e-01;
    const double pio2_1 = 1.57079632673412561417e+00;
    const double pio2_1t = 6.07710050650619224932e-11;
    const double pio2_2 = 6.07710050630396597660e-11;
    const double pio2_2t = 2.02226624879595063154e-21;
    const double pio2_3 = 2.02226624871116645580e-21;
    const double pio2_3t = 8.47842766036889956997e-32;
    const double f_n = (x * inv_pio2 + to_int) - to_int;
    const int n = (int)f_n;
    const int ex = (int)(ix >> 20);
    double r = x - f_n * pio2_1;
    double w = f_n * pio2_1t;
    double y0 = r - w;
    if (ex - (int)((P_high_word(y0) >> 20) & 0x7ffu) > 16) {
        double t = r;
        w = f_n * pio2_2;
        r = t - w;
        w = f_n * pio2_2t - ((t - r) - w);
        y0 = r - w;
        if (ex - (int)((P_high_word(y0) >> 20) & 0x7ffu) > 49) {
            t = r;
            w = f_n * pio2_3;
            r = t - w;
            w = f_n * pio2_3t - ((t - r) - w);
            y0 = r - w;
        }
    }
    y[0] = y0;
    y[1] = (r - y0) - w;
    return n;
}

/* x - n pi/2 as y[0] + y[1], and n, for pi/4 < |x| < 2^20 pi/2 (ix: |x|'s high word):
   by a multiple of pi/2 up to 9pi/4, where one subtraction is exact enough, else as the
   medium case. */
static int P_rem_pio2(double x, unsigned int ix, double y[2]) {
    const double pio2_1 = 1.57079632673412561417e+00;
    const double pio2_1t = 6.07710050650619224932e-11;
    int k;
    if (ix <= 0x400f6a7au) {
        if ((ix & 0xfffffu) == 0x921fbu) {
            return P_rem_pio2_medium(x, ix, y);
        }
        k = ix <= 0x4002d97cu ? 1 : 2;
    } else if (ix <= 0x401c463bu) {
        if (ix <= 0x4015fdbcu) {
            if (ix == 0x4012d97cu) {
                return P_rem_pio2_medium(x, ix, y);
            }
            k = 3;
        } else {
            if (ix == 0x401921fbu) {
                return P_rem_pio2_medium(x, ix, y);
            }
            k = 4;
        }
    } else {
        return P_rem_pio2_medium(x, ix, y);
    }
    if (x > 0.0) {
        const double z = x - k * pio2_1;
        y[0] = z - k * pio2_1t;
        y[1] = (z - y[0]) - k * pio2_1t;
        return k;
    } else {
        const double z = x + k * pio2_1;
        y[0] = z + k * pio2_1t;
        y[1] = (z - y[0]) + k * pio2_1t;
        return -k;
    }
}

/* sin x into *s and cos x into *c. */
static void P_sin_cos(double x, double *s, double *c) {
    const unsigned int ix = P_high_word(x) & 0x7fffffffu;
    double y[2];
    double sine;
    double cosine;
    int n;
    if (ix <= 0x3fe921fbu) {
        if (ix < 0x3e46a09eu) {
            /* |x| < 2^-27 sqrt(2): sin x rounds to x, cos x to 1. */
            *s = x;
            *c = 1.0;
            return;
        }
        *s = P_k_sin(x, 0.0, 0);
        *c = P_k_cos(x, 0.0);
        return;
    }
    if (ix >= 0x413921fbu) {
        /* |x| >= 2^20 pi/2, an infinity or NaN. */
        *s = sin(x);
        *c = cos(x);
        return;
    }
    n = P_rem_pio2(x, ix, y);
    sine = P_k_sin(y[0], y[1], 1);
    cosine = P_k_cos(y[0], y[1]);
    switch (n & 3) {
    case 0:
        *s = sine;
        *c = cosine;
        break;
    case 1:
        *s = cosine;
        *c = -sine;
        break;
    case 2:
        *s = -sine;
        *c = -cosine;
        break;
    default:
        *s = -cosine;
        *c = sine;
        break;
    }
}

";
