//! ALE shifting under a flow (thesis §3.6.2, eq. 3.72, Figs 3.6–3.8) at small size: the
//! Cartesian cloud of the unit square advected by the Taylor–Green cell for two turns and back.

use meshless::progress::Silent;
use meshless::study::log_log_slope;
use meshless::volume::ale::{advect_with_shifting, taylor_green_cell, AleRun, AleSetup};

fn run(n: usize, alpha: f64) -> AleRun<2> {
    let setup = AleSetup::new(2, vec![n], vec![alpha]);
    advect_with_shifting(&setup, n, alpha, &taylor_green_cell::<2>, &Silent).unwrap()
}

/// Fig. 3.7: the time-averaged Stokes error falls like a power of α (thesis α^-0.65).
#[test]
fn fig_3_7_the_averaged_stokes_error_falls_like_a_power_of_alpha() {
    let alphas = [0.3, 0.03, 0.003];
    let errors: Vec<f64> = alphas.iter().map(|&a| run(400, a).time_averaged_stokes).collect();
    let slope = log_log_slope(&alphas, &errors).unwrap();
    assert!(
        (-0.8..=-0.45).contains(&slope),
        "slope {slope}, errors {errors:?}"
    );
}

/// Figs 3.6 and 3.8 for α = 0: the run is reversible (the history is symmetric about the
/// reversal and the cloud comes back), and the averaged error grows under refinement like h⁻¹.
#[test]
fn fig_3_8_without_shifting_the_error_history_is_symmetric_and_grows_like_inverse_h() {
    let runs = [run(100, 0.0), run(400, 0.0)];
    for r in &runs {
        let history: Vec<f64> = r.history.iter().map(|&(_, e)| e).collect();
        let (last, peak) = (
            history.len() - 1,
            history.iter().copied().fold(0.0, f64::max),
        );
        // RK4 is reversible only to its truncation error, which moves the nodes by about 1e-6
        // spacings; the near-Cartesian start is where that shows most.
        for k in 0..=last {
            let (a, b) = (history[k], history[last - k]);
            assert!((a - b).abs() <= 1e-5 * peak, "step {k}: {a} against {b}");
        }
        assert!(r.return_distance < 1e-6, "{}", r.return_distance);
    }
    let h: Vec<f64> = runs.iter().map(|r| r.h).collect();
    let e: Vec<f64> = runs.iter().map(|r| r.time_averaged_stokes).collect();
    let slope = log_log_slope(&h, &e).unwrap();
    assert!(
        (-1.25..=-0.7).contains(&slope),
        "slope {slope}, errors {e:?}"
    );
}

/// Fig. 3.6: with shifting the error leaves the reversible history, sits on a plateau and stays
/// far below the unshifted error at the reversal.
#[test]
fn fig_3_6_shifting_holds_the_error_on_a_plateau() {
    let (shifted, free) = (run(400, 0.1), run(400, 0.0));
    let mid = |r: &AleRun<2>| r.history[(r.history.len() - 1) / 2].1;
    assert!(
        mid(&shifted) < 0.25 * mid(&free),
        "{} against {}",
        mid(&shifted),
        mid(&free)
    );
    // The plateau: the error over the second and the fourth quarters of the run agree.
    let quarter = |r: &AleRun<2>, q: usize| {
        let n = r.history.len() - 1;
        let part = &r.history[q * n / 4..(q + 1) * n / 4];
        part.iter().map(|&(_, e)| e).sum::<f64>() / part.len() as f64
    };
    let (second, fourth) = (quarter(&shifted, 1), quarter(&shifted, 3));
    assert!(
        (second / fourth - 1.0).abs() < 0.5,
        "{second} against {fourth}"
    );
}
