use super::*;
use crate::colour::ColourSpace;
use proptest::prelude::*;

const MG: Solver = Solver::Multigrid { tolerance: 1e-6, max_cycles: 100 };

fn smooth(w: usize, h: usize, phase: f32) -> Plane {
    // A smooth test field x* = 0.5 + 0.3 sin·cos (tests "analytic solution").
    Plane::from_fn(w, h, |x, y| {
        0.5 + 0.3 * (0.11 * x as f32 + phase).sin() * (0.07 * y as f32 - 0.5 * phase).cos()
    })
}

fn disk(w: usize, h: usize, cx: f32, cy: f32, r: f32) -> Plane {
    Plane::from_fn(w, h, |x, y| {
        let (dx, dy) = (x as f32 - cx, y as f32 - cy);
        f32::from(u8::from(dx * dx + dy * dy <= r * r))
    })
}

fn ring(w: usize, h: usize) -> Plane {
    let (cx, cy) = (w as f32 / 2.0, h as f32 / 2.0);
    let r = 0.4 * w.min(h) as f32;
    Plane::from_fn(w, h, |x, y| {
        let d = ((x as f32 - cx).powi(2) + (y as f32 - cy).powi(2)).sqrt();
        f32::from(u8::from(d <= r && d >= 0.5 * r))
    })
}

fn two_blobs(w: usize, h: usize) -> Plane {
    let a = disk(w, h, 0.3 * w as f32, 0.35 * h as f32, 0.15 * w.min(h) as f32);
    let b = disk(w, h, 0.7 * w as f32, 0.65 * h as f32, 0.2 * w.min(h) as f32);
    Plane::from_vec(w, h, a.data().iter().zip(b.data()).map(|(a, b)| a.max(*b)).collect()).unwrap()
}

/// A mask that touches the left, top and right image borders (Neumann there).
fn border_mask(w: usize, h: usize) -> Plane {
    Plane::from_fn(w, h, |x, y| f32::from(u8::from(y < h / 2 || x < 3 || (x + y) % 7 == 0)))
}

fn noise(w: usize, h: usize, seed: u64) -> Plane {
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let data = (0..w * h)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 40) as f32 / (1u64 << 24) as f32
        })
        .collect();
    Plane::from_vec(w, h, data).unwrap()
}

/// `L u` with the image's in-image neighbours (Neumann), f64.
fn lap(u: &Plane, x: usize, y: usize) -> f64 {
    neighbours(x, y, u.width(), u.height())
        .map(|(qx, qy)| f64::from(u.get(x, y)) - f64::from(u.get(qx, qy)))
        .sum()
}

/// Independent f64 reference: unpreconditioned CG on the system of the module header,
/// matrix-free from the formula, to 1e-13.
fn reference(b: &Plane, g: &Plane, mask: &Plane, lambda: f32) -> Vec<f64> {
    let (w, h) = (b.width(), b.height());
    let lam = f64::from(lambda);
    let idx: Vec<(usize, usize)> = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .filter(|&(x, y)| is_masked(mask.get(x, y)))
        .collect();
    let mut pos = vec![usize::MAX; w * h];
    for (k, &(x, y)) in idx.iter().enumerate() {
        pos[y * w + x] = k;
    }
    let apply = |v: &[f64]| -> Vec<f64> {
        idx.iter()
            .map(|&(x, y)| {
                let k = pos[y * w + x];
                let mut s = lam * v[k];
                for (qx, qy) in neighbours(x, y, w, h) {
                    s += v[k];
                    if pos[qy * w + qx] != usize::MAX {
                        s -= v[pos[qy * w + qx]];
                    }
                }
                s
            })
            .collect()
    };
    let f: Vec<f64> = idx.iter().map(|&(x, y)| rhs_at(b, g, mask, lam, x, y)).collect();
    let n = idx.len();
    let mut xv = vec![0.0; n];
    let mut r = f.clone();
    let mut p = r.clone();
    let fn2: f64 = f.iter().map(|v| v * v).sum();
    let mut rr = fn2;
    for _ in 0..20 * n + 100 {
        if rr <= 1e-26 * fn2 || rr == 0.0 {
            break;
        }
        let q = apply(&p);
        let alpha = rr / p.iter().zip(&q).map(|(a, b)| a * b).sum::<f64>();
        for i in 0..n {
            xv[i] += alpha * p[i];
            r[i] -= alpha * q[i];
        }
        let rr2: f64 = r.iter().map(|v| v * v).sum();
        for i in 0..n {
            p[i] = r[i] + rr2 / rr * p[i];
        }
        rr = rr2;
    }
    let mut out: Vec<f64> = b.data().iter().map(|&v| f64::from(v)).collect();
    for (k, &(x, y)) in idx.iter().enumerate() {
        out[y * w + x] = xv[k];
    }
    out
}

fn max_diff(a: &Plane, b: &[f64]) -> f64 {
    a.data().iter().zip(b).map(|(&x, &y)| (f64::from(x) - y).abs()).fold(0.0, f64::max)
}

fn max_diff_planes(a: &Plane, b: &Plane) -> f32 {
    a.data().iter().zip(b.data()).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max)
}

fn assert_outside_is_b(x: &Plane, b: &Plane, mask: &Plane) {
    for i in 0..b.data().len() {
        if !is_masked(mask.data()[i]) {
            assert_eq!(x.data()[i].to_bits(), b.data()[i].to_bits(), "pixel {i} outside the mask changed");
        }
    }
}

#[test]
fn analytic_g_equals_b_gives_x_star_for_any_lambda() {
    let (w, h) = (64, 48);
    let xs = smooth(w, h, 0.3);
    let mask = disk(w, h, 30.0, 25.0, 18.0);
    for lambda in [0.0, 0.05, 1.0, 100.0] {
        let (x, st) = solve_screened(&xs, &xs, &mask, lambda, MG, None).unwrap();
        // Starting from b = x* is already the answer: start from zeros to make it work.
        let zero = Plane::zeros(w, h);
        let (x0, st0) = solve_screened(&xs, &xs, &mask, lambda, MG, Some(&zero)).unwrap();
        assert!(max_diff_planes(&x, &xs) < 1e-6, "λ={lambda}: {st:?}");
        assert!(max_diff_planes(&x0, &xs) < 2e-5, "λ={lambda} from 0: {st0:?}");
        assert!(st0.iterations > 0);
        assert_outside_is_b(&x0, &xs, &mask);
    }
}

#[test]
fn whole_image_screened_with_g_equals_b() {
    let (w, h) = (40, 31);
    let xs = smooth(w, h, 1.1);
    let mask = Plane::filled(w, h, 1.0);
    let zero = Plane::zeros(w, h);
    let (x, _) = solve_screened(&xs, &xs, &mask, 0.05, MG, Some(&zero)).unwrap();
    assert!(max_diff_planes(&x, &xs) < 2e-5);
}

#[test]
fn known_discrete_solution_with_b_different_from_g() {
    // Choose x*, g; set b = x* outside the mask and, inside, b = x* + L(x* − g)/λ, so
    // that x* solves λ b + L g = (λ + L) x* exactly (module header equation).
    let (w, h) = (57, 43);
    let xs = smooth(w, h, 0.7);
    let g = smooth(w, h, 2.0);
    for (lambda, mask) in
        [(0.05, disk(w, h, 28.0, 21.0, 17.0)), (0.5, ring(w, h)), (2.0, Plane::filled(w, h, 1.0))]
    {
        let mut b = xs.clone();
        let d = Plane::from_vec(w, h, xs.data().iter().zip(g.data()).map(|(a, b)| a - b).collect()).unwrap();
        for y in 0..h {
            for x in 0..w {
                if is_masked(mask.get(x, y)) {
                    b.set(x, y, (f64::from(xs.get(x, y)) + lap(&d, x, y) / f64::from(lambda)) as f32);
                }
            }
        }
        let (x, st) = solve_screened(&b, &g, &mask, lambda, MG, None).unwrap();
        assert!(max_diff_planes(&x, &xs) < 1e-5, "λ={lambda}: {} {st:?}", max_diff_planes(&x, &xs));
        assert_outside_is_b(&x, &b, &mask);
    }
}

#[test]
fn matches_independent_f64_reference_on_irregular_masks() {
    for (w, h) in [(37, 53), (64, 64), (50, 33)] {
        let b = smooth(w, h, 0.2);
        let g = noise(w, h, 7);
        let masks = [
            ("disk", disk(w, h, w as f32 / 2.0, h as f32 / 2.0, 0.3 * w.min(h) as f32)),
            ("ring", ring(w, h)),
            ("two blobs", two_blobs(w, h)),
            ("border", border_mask(w, h)),
            ("one pixel", disk(w, h, 5.0, 9.0, 0.0)),
            ("corner pixel", disk(w, h, 0.0, 0.0, 0.0)),
        ];
        for (name, mask) in &masks {
            for lambda in [0.0, 0.05] {
                // Error ≤ κ(A)·residual: the border mask at λ = 0 (Neumann on three
                // sides) is ill-conditioned enough that 1e-6 leaves ~1e-5 of error,
                // so ask for 1e-7 (the solver stops at the f32 floor if it is higher).
                let tight = Solver::Multigrid { tolerance: 1e-7, max_cycles: 100 };
                let (x, st) = solve_screened(&b, &g, mask, lambda, tight, None).unwrap();
                let r = reference(&b, &g, mask, lambda);
                let e = max_diff(&x, &r);
                assert!(e < 1e-5, "{name} {w}x{h} λ={lambda}: max err {e}, {st:?}");
                assert!(st.relative_residual.unwrap() < 5e-6, "{name} {w}x{h} λ={lambda}: {st:?}");
                // The solver's own f64 residual is that of the formula (up to the f32
                // rounding of its rhs, ~6e-8 relative).
                let indep = relative_residual(&x, &b, &g, mask, lambda);
                assert!(
                    (indep - st.relative_residual.unwrap()).abs() <= 1e-7 + 0.02 * indep,
                    "{indep} vs {st:?}"
                );
                assert!(st.iterations <= 30, "{name} {w}x{h} λ={lambda}: {st:?}");
                assert_outside_is_b(&x, &b, mask);
            }
        }
    }
}

#[test]
fn multigrid_and_converged_gauss_seidel_agree() {
    let (w, h) = (37, 53);
    let b = smooth(w, h, 0.9);
    let g = noise(w, h, 3);
    for mask in [disk(w, h, 18.0, 26.0, 14.0), two_blobs(w, h), border_mask(w, h)] {
        for lambda in [0.0, 0.05] {
            let (xm, _) = solve_screened(&b, &g, &mask, lambda, MG, None).unwrap();
            let (xg, sg) =
                solve_screened(&b, &g, &mask, lambda, Solver::GaussSeidel { iterations: 4000 }, None)
                    .unwrap();
            assert!(max_diff_planes(&xm, &xg) <= 1e-4, "{} {sg:?}", max_diff_planes(&xm, &xg));
            assert_eq!(sg.iterations, 4000);
            assert_outside_is_b(&xg, &b, &mask);
        }
    }
}

#[test]
fn fused_sweep_equals_two_half_sweeps_bit_for_bit() {
    // Large enough for several parallel bands (multigrid::PARALLEL_CELLS), and small.
    for (w, h) in [(203, 151), (17, 9), (5, 1), (1, 6), (30, 2)] {
        let mask = two_blobs(w, h);
        let active: Vec<bool> = mask.data().iter().map(|&v| is_masked(v)).collect();
        let count: Vec<u8> = (0..w * h)
            .map(|p| {
                let (x, y) = (p % w, p / w);
                u8::from(x > 0) + u8::from(x + 1 < w) + u8::from(y > 0) + u8::from(y + 1 < h)
            })
            .collect();
        let (lv, _) = multigrid::fine_level(w, h, &active, &count, 0.05);
        let f: Vec<f32> =
            noise(w, h, 5).data().iter().zip(&active).map(|(&v, &a)| if a { v } else { 0.0 }).collect();
        let x0: Vec<f32> =
            noise(w, h, 6).data().iter().zip(&active).map(|(&v, &a)| if a { v } else { 0.0 }).collect();
        for c0 in [0, 1] {
            let (mut a, mut b) = (x0.clone(), x0.clone());
            multigrid::half_sweep(&lv, &mut a, &f, c0);
            multigrid::half_sweep(&lv, &mut a, &f, 1 - c0);
            multigrid::sweep_pair(&lv, &mut b, &f, c0);
            assert!(a.iter().zip(&b).all(|(p, q)| p.to_bits() == q.to_bits()), "{w}x{h} c0={c0}");
        }
    }
}

#[test]
fn simd_dispatch_gives_the_baseline_bits() {
    // The kernels run for the CPU's widest extension (multigrid::wide); forced to the
    // baseline build they must give the same bits: no FMA contraction, no reassociation.
    use std::sync::atomic::Ordering;
    let (w, h) = (203, 151);
    let b = Image::from_fn(w, h, ColourSpace::LinRec709, |x, y| {
        [0.3, 0.5 + 0.001 * x as f32, 0.2 + 0.002 * y as f32]
    });
    let n = noise(w, h, 3);
    let g = Image::from_fn(w, h, ColourSpace::LinRec709, |x, y| {
        let n = n.data()[y * w + x];
        [n, 0.5 * n, 0.25 + n]
    });
    let mask = two_blobs(w, h);
    for lambda in [0.0, 0.05] {
        let wide = solve_screened_rgb(&b, &g, &mask, lambda, MG, None).unwrap();
        crate::simd::BASELINE_ONLY.store(true, Ordering::Relaxed);
        let base = solve_screened_rgb(&b, &g, &mask, lambda, MG, None);
        crate::simd::BASELINE_ONLY.store(false, Ordering::Relaxed);
        let base = base.unwrap();
        let bits = |im: &Image| im.pixels().iter().flatten().map(|v| v.to_bits()).collect::<Vec<u32>>();
        assert_eq!(bits(&wide.0), bits(&base.0), "lambda {lambda}");
        assert_eq!(wide.1, base.1);
    }
}

#[test]
fn in_place_solve_is_the_copying_one_and_leaves_x_alone_on_error() {
    let (w, h) = (64, 48);
    let b = Image::from_fn(w, h, ColourSpace::LinRec709, |x, y| [0.1 * x as f32, 0.2, 0.01 * y as f32]);
    let g = Image::from_fn(w, h, ColourSpace::LinRec709, |x, y| [0.2, 0.1 * y as f32, 0.03 * x as f32]);
    for mask in [two_blobs(w, h), Plane::from_vec(w, h, vec![1.0; w * h]).unwrap()] {
        let (want, stats) = solve_screened_rgb(&b, &g, &mask, 0.05, MG, None).unwrap();
        let mut x = b.clone();
        assert_eq!(solve_screened_rgb_in_place(&mut x, &g, &mask, 0.05, MG, None).unwrap(), stats);
        assert_eq!(x, want);
    }
    let mut x = b.clone();
    assert!(solve_screened_rgb_in_place(&mut x, &g, &two_blobs(w, h), f32::NAN, MG, None).is_err());
    assert_eq!(x, b);
}

#[test]
fn result_does_not_depend_on_thread_count() {
    // Large enough for parallel bands and parallel reductions.
    let (w, h) = (260, 190);
    let b = smooth(w, h, 0.3);
    let g = noise(w, h, 12);
    let mask = ring(w, h);
    let run = |threads: usize, solver: Solver| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| solve_screened(&b, &g, &mask, 0.05, solver, None).unwrap())
    };
    for solver in [MG, Solver::GaussSeidel { iterations: 7 }] {
        let (x1, s1) = run(1, solver);
        let (x3, s3) = run(3, solver);
        assert_eq!(x1, x3, "{solver:?}");
        assert_eq!(s1, s3);
    }
}

#[test]
fn gauss_seidel_starts_from_init() {
    let (w, h) = (20, 20);
    let b = smooth(w, h, 0.0);
    let g = noise(w, h, 1);
    let init = smooth(w, h, 1.0);
    let mask = disk(w, h, 10.0, 10.0, 6.0);
    let (x, st) =
        solve_screened(&b, &g, &mask, 0.0, Solver::GaussSeidel { iterations: 0 }, Some(&init)).unwrap();
    assert_eq!(st.iterations, 0);
    for i in 0..w * h {
        let want = if is_masked(mask.data()[i]) { init.data()[i] } else { b.data()[i] };
        assert_eq!(x.data()[i].to_bits(), want.to_bits());
    }
    // A few sweeps reduce the residual but do not solve (the paper's dependence on N).
    let (_, s5) =
        solve_screened(&b, &g, &mask, 0.0, Solver::GaussSeidel { iterations: 5 }, Some(&init)).unwrap();
    let (_, s50) =
        solve_screened(&b, &g, &mask, 0.0, Solver::GaussSeidel { iterations: 50 }, Some(&init)).unwrap();
    let rr = |s: SolveStats| s.relative_residual.unwrap();
    assert!(rr(s50) < rr(s5) && rr(s5) < rr(st));
}

#[test]
fn multigrid_does_not_depend_on_init() {
    let (w, h) = (61, 47);
    let b = smooth(w, h, 0.4);
    let g = noise(w, h, 11);
    let mask = two_blobs(w, h);
    let (x1, _) = solve_screened(&b, &g, &mask, 0.05, MG, None).unwrap();
    let (x2, _) = solve_screened(&b, &g, &mask, 0.05, MG, Some(&noise(w, h, 5))).unwrap();
    let (x3, _) = solve_screened(&b, &g, &mask, 0.05, MG, Some(&Plane::filled(w, h, 100.0))).unwrap();
    assert!(max_diff_planes(&x1, &x2) < 1e-5);
    assert!(max_diff_planes(&x1, &x3) < 1e-5);
}

#[test]
fn large_lambda_gives_b() {
    let (w, h) = (33, 29);
    let b = smooth(w, h, 0.1);
    let g = noise(w, h, 2);
    let mask = disk(w, h, 16.0, 14.0, 12.0);
    let (x, _) = solve_screened(&b, &g, &mask, 1e7, MG, None).unwrap();
    assert!(max_diff_planes(&x, &b) < 1e-5);
}

#[test]
fn empty_mask_is_b_bit_for_bit() {
    let (w, h) = (23, 17);
    let b = smooth(w, h, 0.1);
    let g = noise(w, h, 2);
    for solver in [MG, Solver::GaussSeidel { iterations: 10 }] {
        let (x, st) = solve_screened(&b, &g, &Plane::zeros(w, h), 0.3, solver, None).unwrap();
        assert_eq!(x, b);
        assert_eq!(st, SolveStats { iterations: 0, relative_residual: Some(0.0) });
    }
}

#[test]
fn one_by_one_and_thin_images() {
    for (w, h) in [(1, 1), (1, 9), (12, 1), (2, 2)] {
        let b = smooth(w, h, 0.1);
        let g = noise(w, h, 4);
        let mask = Plane::filled(w, h, 1.0);
        for lambda in [0.0, 0.1] {
            let (x, st) = solve_screened(&b, &g, &mask, lambda, MG, None).unwrap();
            let r = reference(&b, &g, &mask, lambda);
            if lambda > 0.0 {
                assert!(max_diff(&x, &r) < 1e-5, "{w}x{h} {st:?}");
            }
            // Whole image: a direct solve, which reports no residual; measure it.
            assert_eq!(st.relative_residual, None);
            let rr = relative_residual(&x, &b, &g, &mask, lambda);
            assert!(rr < 1e-5, "{w}x{h} λ={lambda} {rr} {st:?}");
        }
    }
}

#[test]
fn whole_image_lambda_zero_is_g_plus_mean_offset() {
    let (w, h) = (30, 20);
    let b = smooth(w, h, 0.1);
    let g = noise(w, h, 9);
    let mask = Plane::filled(w, h, 1.0);
    let (x, st) = solve_screened(&b, &g, &mask, 0.0, MG, None).unwrap();
    assert_eq!(st.relative_residual, None);
    assert!(relative_residual(&x, &b, &g, &mask, 0.0) < 1e-5);
    let mean = |p: &Plane| p.data().iter().map(|&v| f64::from(v)).sum::<f64>() / p.data().len() as f64;
    assert!((mean(&x) - mean(&b)).abs() < 1e-6);
    // ... and it is the λ → 0⁺ limit of the screened solution.
    let (xs, _) = solve_screened(&b, &g, &mask, 1e-4, MG, None).unwrap();
    assert!(max_diff_planes(&x, &xs) < 5e-3, "{}", max_diff_planes(&x, &xs));
}

#[test]
fn bad_input_is_a_typed_error() {
    let (w, h) = (8, 8);
    let p = Plane::zeros(w, h);
    let small = Plane::zeros(7, 8);
    let mut nan = Plane::zeros(w, h);
    nan.set(3, 4, f32::NAN);
    let cases: Vec<Result<(Plane, SolveStats)>> = vec![
        solve_screened(&p, &small, &p, 0.1, MG, None),
        solve_screened(&p, &p, &small, 0.1, MG, None),
        solve_screened(&p, &p, &p, 0.1, MG, Some(&small)),
        solve_screened(&p, &p, &p, -1.0, MG, None),
        solve_screened(&p, &p, &p, f32::NAN, MG, None),
        solve_screened(&p, &p, &p, f32::INFINITY, MG, None),
        solve_screened(&nan, &p, &p, 0.1, MG, None),
        solve_screened(&p, &nan, &p, 0.1, MG, None),
        solve_screened(&p, &p, &p, 0.1, Solver::Multigrid { tolerance: 0.0, max_cycles: 5 }, None),
        solve_screened(&p, &p, &p, 0.1, Solver::Multigrid { tolerance: 1e-6, max_cycles: 0 }, None),
    ];
    for (i, c) in cases.into_iter().enumerate() {
        assert!(matches!(c, Err(Error::Parameter { .. })), "case {i}: {c:?}");
    }
    assert!(relative_residual(&small, &p, &p, &p, 0.1).is_nan());
}

#[test]
fn rgb_matches_per_channel_solves() {
    let (w, h) = (45, 38);
    let mk = |ph: f32| {
        let (r, g, b) = (smooth(w, h, ph), smooth(w, h, ph + 1.0), noise(w, h, ph as u64 + 3));
        Image::from_fn(w, h, ColourSpace::LinRec709, |x, y| [r.get(x, y), g.get(x, y), b.get(x, y)])
    };
    let (b, g) = (mk(0.0), mk(2.0));
    let mask = ring(w, h);
    let (x, stats) = solve_screened_rgb(&b, &g, &mask, 0.05, MG, None).unwrap();
    for (c, st) in stats.iter().enumerate() {
        let (xc, sc) = solve_screened(&b.channel(c), &g.channel(c), &mask, 0.05, MG, None).unwrap();
        assert_eq!(x.channel(c), xc, "channel {c}");
        assert_eq!(*st, sc);
    }
    assert!(
        solve_screened_rgb(&b, &Image::new(w, h + 1, ColourSpace::LinRec709), &mask, 0.05, MG, None).is_err()
    );
}

#[test]
fn residual_function_agrees_with_reference() {
    let (w, h) = (25, 19);
    let b = smooth(w, h, 0.5);
    let g = noise(w, h, 8);
    let mask = two_blobs(w, h);
    let r = reference(&b, &g, &mask, 0.2);
    let x = Plane::from_vec(w, h, r.iter().map(|&v| v as f32).collect()).unwrap();
    assert!(relative_residual(&x, &b, &g, &mask, 0.2) < 1e-6);
    assert!(relative_residual(&b, &b, &g, &mask, 0.2) > 1e-2);
}

fn arb_problem() -> impl Strategy<Value = (Plane, Plane, Plane, f32)> {
    (1usize..40, 1usize..40, any::<u64>(), 0u8..4, prop_oneof![Just(0.0f32), 0.0f32..2.0]).prop_map(
        |(w, h, seed, kind, lambda)| {
            let b = noise(w, h, seed);
            let g = noise(w, h, seed ^ 0xABCD);
            let r = noise(w, h, seed.rotate_left(17));
            let mask = match kind {
                // Random speckle.
                0 => Plane::from_vec(w, h, r.data().iter().map(|&v| f32::from(u8::from(v < 0.6))).collect())
                    .unwrap(),
                // A random disk, possibly touching the borders.
                1 => disk(
                    w,
                    h,
                    r.data()[0] * w as f32,
                    r.data()[r.data().len() / 2] * h as f32,
                    0.5 * w.max(h) as f32 * r.data()[r.data().len() - 1],
                ),
                2 => two_blobs(w, h),
                _ => border_mask(w, h),
            };
            (b, g, mask, lambda)
        },
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn residual_below_tolerance((b, g, mask, lambda) in arb_problem()) {
        let solver = Solver::Multigrid { tolerance: 1e-5, max_cycles: 200 };
        let (x, st) = solve_screened(&b, &g, &mask, lambda, solver, None).unwrap();
        // Whole-image masks take the direct solve, which reports no residual: measure it.
        let rr = st.relative_residual.unwrap_or_else(|| relative_residual(&x, &b, &g, &mask, lambda));
        prop_assert!(rr <= 2e-5, "{} {:?} λ={}", rr, st, lambda);
        prop_assert!(st.iterations <= 60, "{:?}", st);
        assert_outside_is_b(&x, &b, &mask);
    }
}

/// Multigrid even where [`solve_screened`] would take the DCT (whole-image masks).
fn solve_multigrid(b: &Plane, g: &Plane, mask: &Plane, lambda: f32, tolerance: f32) -> (Plane, SolveStats) {
    let solver = Solver::Multigrid { tolerance, max_cycles: 200 };
    let prep = prepare_with(mask, lambda, solver, false);
    assert!(matches!(prep, Prepared::Grid { .. }));
    solve_prepared(&prep, b, g, mask, lambda, solver, None)
}

#[test]
fn whole_image_takes_the_dct_and_matches_multigrid_and_reference() {
    for (w, h) in [(1, 1), (1, 9), (12, 1), (2, 2), (3, 5), (37, 53), (64, 48), (30, 27)] {
        let b = smooth(w, h, 0.3);
        let g = noise(w, h, 5);
        let mask = Plane::filled(w, h, 1.0);
        assert!(matches!(prepare(&mask, 0.05, MG), Prepared::Dct(_)));
        for lambda in [0.01, 0.05, 1.0, 50.0] {
            let (x, st) = solve_screened(&b, &g, &mask, lambda, MG, None).unwrap();
            assert_eq!(st.iterations, 0);
            let r = reference(&b, &g, &mask, lambda);
            // f64 transforms: only the final rounding to f32 is left.
            assert!(max_diff(&x, &r) < 1e-6, "{w}x{h} λ={lambda}: {}", max_diff(&x, &r));
            assert_eq!(st.relative_residual, None, "a direct solve reports no residual");
            let indep = relative_residual(&x, &b, &g, &mask, lambda);
            assert!(indep < 2e-6, "{w}x{h} λ={lambda}: {indep}");
            let (xm, sm) = solve_multigrid(&b, &g, &mask, lambda, 1e-7);
            assert!(max_diff_planes(&x, &xm) < 1e-5, "{w}x{h} λ={lambda}: {sm:?}");
        }
    }
}

#[test]
fn whole_image_dct_keeps_constants_and_the_mean_and_tends_to_b() {
    let (w, h) = (45, 32);
    let mask = Plane::filled(w, h, 1.0);
    let c = Plane::filled(w, h, 0.37);
    let (x, _) = solve_screened(&c, &c, &mask, 0.05, MG, None).unwrap();
    assert!(max_diff_planes(&x, &c) < 1e-6);
    let b = smooth(w, h, 0.8);
    let g = noise(w, h, 12);
    // Summing (λ + L) x = λ b + L g over the image: mean x = mean b (L's columns sum to 0).
    let mean = |p: &Plane| p.data().iter().map(|&v| f64::from(v)).sum::<f64>() / p.data().len() as f64;
    for lambda in [0.001, 0.05, 3.0] {
        let (x, _) = solve_screened(&b, &g, &mask, lambda, MG, None).unwrap();
        assert!((mean(&x) - mean(&b)).abs() < 1e-6, "λ={lambda}");
    }
    // g + constant has the same gradients as g: only the offset changes.
    let g2 = Plane::from_vec(w, h, g.data().iter().map(|v| v + 2.0).collect()).unwrap();
    let (x1, _) = solve_screened(&b, &g, &mask, 0.05, MG, None).unwrap();
    let (x2, _) = solve_screened(&b, &g2, &mask, 0.05, MG, None).unwrap();
    assert!(max_diff_planes(&x1, &x2) < 1e-5);
    let (xb, _) = solve_screened(&b, &g, &mask, 1e7, MG, None).unwrap();
    assert!(max_diff_planes(&xb, &b) < 1e-6);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    #[test]
    fn whole_image_dct_solves_and_agrees_with_multigrid(
        w in 1usize..40, h in 1usize..40, seed in any::<u64>(), lambda in 0.001f32..5.0
    ) {
        let b = noise(w, h, seed);
        let g = noise(w, h, seed ^ 0x5555);
        let mask = Plane::filled(w, h, 1.0);
        let (x, st) = solve_screened(&b, &g, &mask, lambda, MG, None).unwrap();
        prop_assert!(st.relative_residual.is_none());
        let rr = relative_residual(&x, &b, &g, &mask, lambda);
        prop_assert!(rr < 2e-6, "{} {:?}", rr, st);
        let (xm, _) = solve_multigrid(&b, &g, &mask, lambda, 1e-7);
        // The error of a 1e-7 residual is at most κ·1e-7 (κ ≤ 1 + 8/λ).
        prop_assert!(max_diff_planes(&x, &xm) < 2e-5 * (1.0 + 1.0 / lambda), "{}", max_diff_planes(&x, &xm));
    }
}
