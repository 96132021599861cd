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

/// The model solved directly: unknowns `B` (4) and each fibre's offset
/// `q_k` (2 each), weighted by each sighting's `weight` (the same for all
/// of a fibre's here), normal equations by Gaussian elimination.
fn direct(positions: &[[f64; 2]], s: &[Sighting], fibres: usize) -> Mat2 {
    let n = 4 + 2 * fibres;
    let mut ata = vec![vec![0.0; n]; n];
    let mut atb = vec![0.0; n];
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
        for r in 0..2 {
            for t in 0..2 {
                let w = x.weight[r][t];
                for i in 0..n {
                    atb[i] += coef[r][i] * w * x.px[t];
                    for j in 0..n {
                        ata[i][j] += coef[r][i] * w * coef[t][j];
                    }
                }
            }
        }
    }
    for c in 0..n {
        let p = (c..n)
            .max_by(|&i, &j| ata[i][c].abs().total_cmp(&ata[j][c].abs()))
            .unwrap();
        ata.swap(c, p);
        atb.swap(c, p);
        let pivot = ata[c].clone();
        for r in (0..n).filter(|&r| r != c) {
            let f = ata[r][c] / pivot[c];
            for (x, p) in ata[r].iter_mut().zip(&pivot).skip(c) {
                *x -= f * p;
            }
            atb[r] -= f * atb[c];
        }
    }
    let x: Vec<f64> = (0..n).map(|i| atb[i] / ata[i][i]).collect();
    [[x[0], x[1]], [x[2], x[3]]]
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
                let want = direct(&positions, &s, starts.len());
                prop_assert!(close(f.um_to_px, want, 1e-7 * want.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()))),
                    "{:?} vs {want:?}", f.um_to_px);
            }
            // Random positions may nearly lie on a line.
            Err(FitError::Collinear) | Err(FitError::Singular) => {}
            Err(e) => prop_assert!(false, "{e}"),
        }
    }
}
