//! The fit on exact synthetic sightings, its refusals, and a property test
//! against a direct least-squares solve of the same model.

use proptest::prelude::*;

use super::*;

/// A map of scale `s` µm/px, the camera turned by `deg`, mirrored or not,
/// with a little shear.
fn map(s: f64, deg: f64, mirrored: bool, shear: f64) -> Mat2 {
    let (sin, cos) = deg.to_radians().sin_cos();
    let m = if mirrored { -1.0 } else { 1.0 };
    // R(deg) · diag(s, m·s) · [[1, shear], [0, 1]]
    mat2::mul([[cos, -sin], [sin, cos]], [[s, s * shear], [0.0, m * s]])
}

/// Fibres at `starts` (px with the stage at 0, 0) seen at every position
/// through the true map `a`.
fn exact(a: Mat2, positions: &[[f64; 2]], starts: &[[f64; 2]]) -> Vec<Sighting> {
    let b = mat2::inverse(a).unwrap();
    let mut out = Vec::new();
    for (k, q) in starts.iter().enumerate() {
        for (j, s) in positions.iter().enumerate() {
            let d = mat2::mul_vec(b, *s);
            out.push(Sighting::new(k, j, [q[0] + d[0], q[1] + d[1]]));
        }
    }
    out
}

fn close(a: Mat2, b: Mat2, tol: f64) -> bool {
    a.iter()
        .flatten()
        .zip(b.iter().flatten())
        .all(|(x, y)| (x - y).abs() <= tol)
}

const CROSS: [[f64; 2]; 5] = [
    [0.0, 0.0],
    [1500.0, 0.0],
    [-1500.0, 0.0],
    [0.0, 1500.0],
    [0.0, -1500.0],
];

#[test]
fn exact_sightings_give_the_true_map_and_no_residuals() {
    let starts = [[200.0, 300.0], [640.0, 120.0], [900.0, 700.0]];
    for a in [
        map(11.0, 0.0, true, 0.0),
        map(11.0, 3.0, true, 0.002),
        map(5.2, -40.0, false, 0.0),
        map(20.0, 170.0, true, -0.01),
    ] {
        let f = fit(&CROSS, &exact(a, &CROSS, &starts)).unwrap();
        assert!(close(f.px_to_um, a, 1e-9), "{:?} vs {a:?}", f.px_to_um);
        assert!(close(
            mat2::mul(f.px_to_um, f.um_to_px),
            [[1.0, 0.0], [0.0, 1.0]],
            1e-12
        ));
        assert_eq!(f.residuals.len(), 15);
        assert!(f.residuals.iter().all(|r| r.um[0].hypot(r.um[1]) < 1e-9));
        let by = f.by_position();
        assert_eq!(by.len(), 5);
        assert!(
            by.iter().all(|p| p.fibres == 3 && p.rms_um < 1e-9),
            "{by:?}"
        );
        assert_eq!(f.mirrored(), mat2::det(a) < 0.0);
        assert!((f.scale_um_per_px() - mat2::det(a).abs().sqrt()).abs() < 1e-9);
    }
}

#[test]
fn the_shape_of_the_map_is_told() {
    let f = fit(
        &CROSS,
        &exact(map(11.0, 3.0, true, 0.0), &CROSS, &[[10.0, 10.0]]),
    )
    .unwrap();
    assert!((f.x_axis_deg() - 3.0).abs() < 1e-9, "{}", f.x_axis_deg());
    let [sx, sy] = f.axis_scales_um();
    assert!((sx - 11.0).abs() < 1e-9 && (sy - 11.0).abs() < 1e-9);
    assert!((f.axes_angle_deg() - 90.0).abs() < 1e-6);
    assert!(f.mirrored());
    let sheared = fit(
        &CROSS,
        &exact(map(11.0, 0.0, false, 0.01), &CROSS, &[[0.0, 0.0]]),
    )
    .unwrap();
    assert!((sheared.axes_angle_deg() - (90.0 - 0.01f64.atan().to_degrees())).abs() < 1e-6);
}

#[test]
fn fibres_seen_at_some_positions_only_still_count() {
    let a = map(11.0, 2.0, true, 0.0);
    let mut s = exact(a, &CROSS, &[[100.0, 100.0], [500.0, 400.0], [50.0, 600.0]]);
    // Fibre 0 left the image at positions 3 and 4; fibre 2 was seen once.
    s.retain(|x| !(x.fibre == 0 && x.position >= 3 || x.fibre == 2 && x.position != 1));
    let f = fit(&CROSS, &s).unwrap();
    assert!(close(f.px_to_um, a, 1e-9));
    // The single sighting tells nothing and has no residual.
    assert!(f.residuals.iter().all(|r| r.fibre != 2));
    let by = f.by_position();
    assert_eq!(
        by.iter().map(|p| p.fibres).collect::<Vec<_>>(),
        [2, 2, 2, 1, 1]
    );
}

#[test]
fn a_fibre_seen_out_of_place_shows_in_its_positions_residual() {
    let a = map(11.0, 0.0, true, 0.0);
    let starts: Vec<[f64; 2]> = (0..6).map(|k| [100.0 + 90.0 * k as f64, 200.0]).collect();
    let mut s = exact(a, &CROSS, &starts);
    // Fibre 4 at position 2 seen 3 px to the right: 33 µm.
    let bad = s
        .iter_mut()
        .find(|x| x.fibre == 4 && x.position == 2)
        .unwrap();
    bad.px[0] += 3.0;
    let by = fit(&CROSS, &s).unwrap().by_position();
    let worst = by
        .iter()
        .max_by(|x, y| x.rms_um.total_cmp(&y.rms_um))
        .unwrap();
    assert_eq!(worst.position, 2, "{by:?}");
    assert_eq!(worst.max.unwrap().1, 4);
    // Most of the 33 µm stays with the sighting (the fibre's own mean and
    // the map take up a little of it).
    assert!(
        worst.max.unwrap().0 > 20.0 && worst.max.unwrap().0 < 33.5,
        "{by:?}"
    );
}

#[test]
fn positions_on_a_line_or_fibres_that_do_not_move_are_refused() {
    let line = [[0.0, 0.0], [1000.0, 0.0], [-1000.0, 0.0], [2000.0, 0.0]];
    let s = exact(
        map(11.0, 0.0, true, 0.0),
        &line,
        &[[10.0, 10.0], [50.0, 50.0]],
    );
    assert_eq!(fit(&line, &s), Err(FitError::Collinear));
    // One position only, or every fibre seen once.
    let s = exact(map(11.0, 0.0, true, 0.0), &CROSS[..1], &[[10.0, 10.0]]);
    assert_eq!(fit(&CROSS[..1], &s), Err(FitError::Collinear));
    let still: Vec<Sighting> = (0..5).map(|j| Sighting::new(0, j, [7.0, 7.0])).collect();
    assert_eq!(fit(&CROSS, &still), Err(FitError::Singular));
    let e = fit(&CROSS[..2], &[Sighting::new(3, 2, [0.0, 0.0])]).unwrap_err();
    assert!(e.to_string().contains("position 2"), "{e}");
}

/// The model solved directly, as a reference that is accurate by itself:
/// unknowns `B` (4) and each fibre's offset `q_k` (2 each), the residual of
/// each sighting weighted by the square root of its `weight`, every column
/// scaled to unit length, solved by Householder QR (backward stable, so its
/// error grows with the design's condition number, not with its square as
/// normal equations' would).
fn direct(positions: &[[f64; 2]], s: &[Sighting], fibres: usize) -> Mat2 {
    let n = 4 + 2 * fibres;
    let mut a: Vec<Vec<f64>> = Vec::new();
    let mut y: Vec<f64> = Vec::new();
    for x in s {
        let q = positions[x.position];
        // Row r of the residual: p[r] − (B[r][0]·s0 + B[r][1]·s1 + q_k[r]).
        let coef: Vec<Vec<f64>> = (0..2)
            .map(|row| {
                let mut c = vec![0.0; n];
                c[2 * row] = q[0];
                c[2 * row + 1] = q[1];
                c[4 + 2 * x.fibre + row] = 1.0;
                c
            })
            .collect();
        let root = sqrt_psd(x.weight);
        for row in &root {
            a.push(
                (0..n)
                    .map(|i| row[0] * coef[0][i] + row[1] * coef[1][i])
                    .collect(),
            );
            y.push(row[0] * x.px[0] + row[1] * x.px[1]);
        }
    }
    let norms: Vec<f64> = (0..n)
        .map(|i| {
            a.iter()
                .map(|row| row[i] * row[i])
                .sum::<f64>()
                .sqrt()
                .max(f64::MIN_POSITIVE)
        })
        .collect();
    for row in &mut a {
        for (v, norm) in row.iter_mut().zip(&norms) {
            *v /= norm;
        }
    }
    let x = householder_solve(a, y, n);
    [
        [x[0] / norms[0], x[1] / norms[1]],
        [x[2] / norms[2], x[3] / norms[3]],
    ]
}

/// The square root of a symmetric positive semi-definite 2×2 matrix:
/// `(M + √det·I) / √(tr + 2√det)`.
fn sqrt_psd(m: Mat2) -> Mat2 {
    let d = mat2::det(m).max(0.0).sqrt();
    let t = (m[0][0] + m[1][1] + 2.0 * d).sqrt();
    [
        [(m[0][0] + d) / t, m[0][1] / t],
        [m[1][0] / t, (m[1][1] + d) / t],
    ]
}

/// The least-squares solution of `a·x ≈ y` (`a` of `n` columns, more rows
/// than columns, full rank) by Householder reflections.
#[allow(clippy::needless_range_loop)] // indices as the algorithm is written
fn householder_solve(mut a: Vec<Vec<f64>>, mut y: Vec<f64>, n: usize) -> Vec<f64> {
    let m = a.len();
    for c in 0..n {
        let norm = (c..m).map(|r| a[r][c] * a[r][c]).sum::<f64>().sqrt();
        let alpha = if a[c][c] > 0.0 { -norm } else { norm };
        let mut v: Vec<f64> = (c..m).map(|r| a[r][c]).collect();
        v[0] -= alpha;
        let vv: f64 = v.iter().map(|x| x * x).sum();
        if vv == 0.0 {
            continue;
        }
        for k in c..n {
            let f = 2.0 * (c..m).map(|r| v[r - c] * a[r][k]).sum::<f64>() / vv;
            for r in c..m {
                a[r][k] -= f * v[r - c];
            }
        }
        let f = 2.0 * (c..m).map(|r| v[r - c] * y[r]).sum::<f64>() / vv;
        for r in c..m {
            y[r] -= f * v[r - c];
        }
    }
    let mut x = vec![0.0; n];
    for r in (0..n).rev() {
        let tail: f64 = (r + 1..n).map(|k| a[r][k] * x[k]).sum();
        x[r] = (y[r] - tail) / a[r][r];
    }
    x
}

/// The condition number (largest over smallest eigenvalue) of the normal
/// matrix the fit solves: `Σ Mᵀ·W·M` over each fibre's sightings less its
/// means, `M = [[Δs0, Δs1, 0, 0], [0, 0, Δs0, Δs1]]`, `W` the fibre's weight.
fn normal_condition(positions: &[[f64; 2]], s: &[Sighting], fibres: usize) -> f64 {
    let mut normal = [[0.0; 4]; 4];
    for k in 0..fibres {
        let own: Vec<&Sighting> = s.iter().filter(|x| x.fibre == k).collect();
        let count = own.len() as f64;
        let mean = own.iter().fold([0.0; 2], |m, x| {
            let q = positions[x.position];
            [m[0] + q[0] / count, m[1] + q[1] / count]
        });
        for x in own {
            let q = positions[x.position];
            let ds = [q[0] - mean[0], q[1] - mean[1]];
            let m = [[ds[0], ds[1], 0.0, 0.0], [0.0, 0.0, ds[0], ds[1]]];
            let w = x.weight;
            for a in 0..4 {
                for c in 0..4 {
                    for r in 0..2 {
                        for t in 0..2 {
                            normal[a][c] += m[r][a] * w[r][t] * m[t][c];
                        }
                    }
                }
            }
        }
    }
    let e = jacobi_eigenvalues(normal);
    let (lo, hi) = e.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &v| {
        (lo.min(v), hi.max(v))
    });
    hi / lo
}

/// How much taking each fibre's means magnifies the rounding of the
/// inputs: the largest pixel coordinate over the typical (root mean
/// square) move in pixels, and the same for the stage positions, at least 1.
fn centring_magnification(positions: &[[f64; 2]], s: &[Sighting], fibres: usize) -> f64 {
    let (mut p_max, mut s_max, mut dp2, mut ds2, mut count) = (0.0f64, 0.0f64, 0.0, 0.0, 0.0);
    for k in 0..fibres {
        let own: Vec<&Sighting> = s.iter().filter(|x| x.fibre == k).collect();
        let n = own.len() as f64;
        let (mp, ms) = own.iter().fold(([0.0; 2], [0.0; 2]), |(mp, ms), x| {
            let q = positions[x.position];
            (
                [mp[0] + x.px[0] / n, mp[1] + x.px[1] / n],
                [ms[0] + q[0] / n, ms[1] + q[1] / n],
            )
        });
        for x in own {
            let q = positions[x.position];
            p_max = p_max.max(x.px[0].abs()).max(x.px[1].abs());
            s_max = s_max.max(q[0].abs()).max(q[1].abs());
            dp2 += (x.px[0] - mp[0]).powi(2) + (x.px[1] - mp[1]).powi(2);
            ds2 += (q[0] - ms[0]).powi(2) + (q[1] - ms[1]).powi(2);
            count += 1.0;
        }
    }
    let dp = (dp2 / count).sqrt();
    let ds = (ds2 / count).sqrt();
    (p_max / dp).max(s_max / ds).max(1.0)
}

/// The eigenvalues of a symmetric 4×4 matrix, by cyclic Jacobi rotations.
#[allow(clippy::needless_range_loop)] // indices as the algorithm is written
fn jacobi_eigenvalues(mut m: [[f64; 4]; 4]) -> [f64; 4] {
    for _sweep in 0..64 {
        let off: f64 = (0..4)
            .flat_map(|i| (0..4).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| m[i][j] * m[i][j])
            .sum();
        let diag: f64 = (0..4).map(|i| m[i][i] * m[i][i]).sum();
        if off <= 1e-32 * diag {
            break;
        }
        for p in 0..4 {
            for q in p + 1..4 {
                if m[p][q] == 0.0 {
                    continue;
                }
                let theta = (m[q][q] - m[p][p]) / (2.0 * m[p][q]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..4 {
                    let (mkp, mkq) = (m[k][p], m[k][q]);
                    m[k][p] = c * mkp - s * mkq;
                    m[k][q] = s * mkp + c * mkq;
                }
                for k in 0..4 {
                    let (mpk, mqk) = (m[p][k], m[q][k]);
                    m[p][k] = c * mpk - s * mqk;
                    m[q][k] = s * mpk + c * mqk;
                }
            }
        }
    }
    [m[0][0], m[1][1], m[2][2], m[3][3]]
}

#[test]
fn the_reference_solve_and_the_condition_are_right_on_a_known_case() {
    // Exact sightings: the reference gives the true map to rounding.
    let a = map(7.0, 25.0, true, 0.0);
    let starts = [[200.0, 300.0], [640.0, 120.0]];
    let want = mat2::inverse(a).unwrap();
    let got = direct(&CROSS, &exact(a, &CROSS, &starts), starts.len());
    assert!(close(got, want, 1e-14), "{got:?} vs {want:?}");
    // The cross spreads equally in X and Y: a perfectly conditioned design.
    let s = exact(a, &CROSS, &starts);
    let k = normal_condition(&CROSS, &s, starts.len());
    assert!((k - 1.0).abs() < 1e-12, "{k}");
    // Moves of 1500 µm in X and 15 µm in Y: 10⁴ in the normal matrix.
    let flat: Vec<[f64; 2]> = CROSS.iter().map(|p| [p[0], p[1] / 100.0]).collect();
    let k = normal_condition(&flat, &exact(a, &flat, &starts), starts.len());
    assert!((k / 1e4 - 1.0).abs() < 1e-9, "{k}");
}

/// The weight of a fibre at `angle` (radians) whose point is `along`
/// as sure along it as across.
fn along_weight(angle: f64, along: f64) -> Mat2 {
    let (s, c) = angle.sin_cos();
    [
        [along * c * c + s * s, (along - 1.0) * c * s],
        [(along - 1.0) * c * s, along * s * s + c * c],
    ]
}

#[test]
fn noise_along_the_fibres_hardly_moves_a_weighted_fit() {
    // Twelve fibres at angles all round, each seen up to 0.5 px off along
    // itself, the more the further the stage went in X (the worst case: an
    // error that follows the moves), exactly across.
    let a = map(11.0, 2.0, true, 0.0);
    let starts: Vec<[f64; 2]> = (0..12).map(|k| [100.0 + 60.0 * k as f64, 300.0]).collect();
    let mut s = exact(a, &CROSS, &starts);
    for x in &mut s {
        let angle = x.fibre as f64 * 0.5;
        let off = 0.5 * CROSS[x.position][0] / 1500.0;
        x.px[0] += off * angle.cos();
        x.px[1] += off * angle.sin();
    }
    let plain = fit(&CROSS, &s).unwrap();
    for x in &mut s {
        x.weight = along_weight(x.fibre as f64 * 0.5, 1.0 / 64.0);
    }
    let weighted = fit(&CROSS, &s).unwrap();
    let off = |f: &StageFit| {
        f.px_to_um
            .iter()
            .flatten()
            .zip(a.iter().flatten())
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
    };
    assert!(off(&plain) > 0.001, "{}", off(&plain));
    assert!(
        off(&weighted) < 0.1 * off(&plain),
        "{} vs {}",
        off(&weighted),
        off(&plain)
    );
}

proptest! {
    #![proptest_config(crate::property_cases::config(256))]

    #[test]
    fn the_fit_is_the_least_squares_solution(
        scale in 2.0f64..30.0,
        deg in -180.0f64..180.0,
        mirrored in any::<bool>(),
        positions in proptest::collection::vec((-3000.0f64..3000.0, -3000.0f64..3000.0), 3..9),
        starts in proptest::collection::vec((0.0f64..2000.0, 0.0f64..2000.0), 1..6),
        noise in proptest::collection::vec(-1.0f64..1.0, 200),
        axes in proptest::collection::vec(0.0f64..std::f64::consts::PI, 6),
        weighted in any::<bool>(),
    ) {
        let positions: Vec<[f64; 2]> = positions.into_iter().map(|(x, y)| [x, y]).collect();
        let starts: Vec<[f64; 2]> = starts.into_iter().map(|(x, y)| [x, y]).collect();
        let a = map(scale, deg, mirrored, 0.0);
        let mut s = exact(a, &positions, &starts);
        for (x, e) in s.iter_mut().zip(noise.chunks(2)) {
            x.px[0] += e[0];
            x.px[1] += e[1];
            if weighted {
                x.weight = along_weight(axes[x.fibre], 0.02);
            }
        }
        match fit(&positions, &s) {
            Ok(f) => {
                // The fit solves 4×4 normal equations in the sightings less
                // their means: its forward error is at most a small multiple
                // of ε·κ(normal matrix)·|b|, times how much the centring
                // magnifies the rounding of the inputs (pixels of up to
                // |p| whose moves are |Δp|, positions of up to |s| whose
                // moves are |Δs|). The multiple covers forming the sums and
                // the elimination; the reference's own error, of order
                // ε·κ(design), is smaller. Over 20,000 explored cases the
                // error was at most 3.6 ε·κ·magnification·|b|.
                let want = direct(&positions, &s, starts.len());
                let kappa = normal_condition(&positions, &s, starts.len());
                let size = want.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
                let magnified = centring_magnification(&positions, &s, starts.len());
                let tol = 32.0 * f64::EPSILON * kappa * magnified * size;
                prop_assert!(close(f.um_to_px, want, tol),
                    "{:?} vs {want:?} (κ = {kappa:.3e}, tolerance {tol:.3e})", f.um_to_px);
            }
            // Random positions may nearly lie on a line.
            Err(FitError::Collinear) | Err(FitError::Singular) => {}
            Err(e) => prop_assert!(false, "{e}"),
        }
    }
}
