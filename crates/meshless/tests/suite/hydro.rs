//! Lagrangian hydrodynamics with volume operators (thesis App. G): the invariances G.5/G.6,
//! the variational form G.9, mass conservation G.3, energy conservation of the leapfrog, the
//! viscous Laplacian, and the Taylor–Green decay at a small size.

use meshless::cloud::SplitMix64;
use meshless::hydro::{
    gresho_profile, run_hydro, Boundary, EquationOfState, EquationOfStateKind, Evaluation, Flow,
    Fluid, HydroSetup, RiemannProblem, Simulation, Space, State, Thermo, ViscousForm,
};
use meshless::kernel::Kernel;
use meshless::neighbors::PeriodicBox;
use meshless::progress::Silent;
use meshless::volume::{PeriodicSphVolumes, SphVolumes, VolumeFunction};
use meshless::{Error, Point};
use std::f64::consts::PI;

fn eos() -> EquationOfState {
    EquationOfState {
        kind: EquationOfStateKind::Tait,
        density: 1.0,
        sound_speed: 10.0,
        background_pressure: 0.5,
        gamma: 7.0,
    }
}

/// A jittered `m × m` lattice of the unit square (every particle inside), random velocities of
/// size `speed` (also the walls suite's).
pub(crate) fn jittered(m: usize, speed: f64, seed: u64) -> (Vec<Point<2>>, Vec<Point<2>>) {
    let mut rng = SplitMix64::new(seed);
    let dx = 1.0 / m as f64;
    let mut x = Vec::new();
    let mut v = Vec::new();
    for k in 0..m * m {
        let (a, b) = ((k % m) as f64, (k / m) as f64);
        x.push(Point::<2>::new(
            (a + 0.5 + 0.5 * (rng.next_f64() - 0.5)) * dx,
            (b + 0.5 + 0.5 * (rng.next_f64() - 0.5)) * dx,
        ));
        v.push(Point::<2>::new(
            speed * (2.0 * rng.next_f64() - 1.0),
            speed * (2.0 * rng.next_f64() - 1.0),
        ));
    }
    (x, v)
}

fn fluid<V: VolumeFunction<2>>(volumes: V, space: Space<2>, h: f64) -> Fluid<2, V> {
    Fluid {
        volumes,
        eos: eos(),
        space,
        kernel: Kernel::WendlandC2,
        h,
        viscosity: 0.05,
        viscous_form: ViscousForm::Central,
        artificial_viscosity: 0.5,
        shifting: 0.0,
        artificial_conductivity: 0.0,
    }
}

fn masses(x: &[Point<2>], volumes: &impl VolumeFunction<2>, seed: u64) -> Vec<f64> {
    let mut rng = SplitMix64::new(seed);
    let v = volumes.volumes(x).unwrap();
    v.iter().map(|v| v * (1.0 + 0.05 * (rng.next_f64() - 0.5))).collect()
}

#[test]
fn forces_sum_to_zero_and_exert_no_torque_without_boundary() {
    // App. G, G.5 and G.6: Σ F_i = 0 (translation invariance of V) and Σ x_i × F_i = 0
    // (rotation invariance), pressure and viscous forces together, to round-off.
    let (x, v) = jittered(14, 1.0, 3);
    let h = 3.0 / 14.0;
    let free = fluid(
        SphVolumes::new(h, Kernel::WendlandC2).unwrap(),
        Space::Free,
        h,
    );
    let m = masses(&x, &free.volumes, 4);
    let e = free.evaluate(&x, &v, &m).unwrap();
    let f = e.total_forces();
    let scale: f64 = f.iter().map(|f| f.norm()).sum();
    let total: Point<2> = f.iter().sum();
    assert!(
        total.norm() < 1e-13 * scale,
        "Σ F = {total:?}, scale {scale}"
    );
    let torque: f64 = x.iter().zip(&f).map(|(x, f)| x[0] * f[1] - x[1] * f[0]).sum();
    let torque_scale: f64 = x.iter().zip(&f).map(|(x, f)| x.norm() * f.norm()).sum();
    assert!(torque.abs() < 1e-13 * torque_scale, "Σ x × F = {torque}");
    assert!(e
        .viscous_forces
        .iter()
        .any(|f| f.norm() > 1e-3 * scale / x.len() as f64));

    let periodic_box = PeriodicBox::unit();
    let volumes = PeriodicSphVolumes::new(h, Kernel::WendlandC2, periodic_box).unwrap();
    let periodic = fluid(volumes, Space::Periodic(periodic_box), h);
    let m = masses(&x, &periodic.volumes, 4);
    let f = periodic.evaluate(&x, &v, &m).unwrap().total_forces();
    let scale: f64 = f.iter().map(|f| f.norm()).sum();
    let total: Point<2> = f.iter().sum();
    assert!(total.norm() < 1e-13 * scale, "periodic Σ F = {total:?}");
}

#[test]
fn pressure_forces_are_minus_the_gradient_of_the_internal_energy() {
    // G.9 is the Euler–Lagrange equation of G.8: F_i = Σ_j P_j ∂V_j/∂x_i = −∂U/∂x_i with
    // U = Σ_j m_j u(m_j / V_j(X)). A finite-difference check of the sign the extracted (G.4)
    // loses.
    let (x, v) = jittered(10, 0.0, 5);
    let h = 0.3;
    let periodic_box = PeriodicBox::unit();
    let volumes = PeriodicSphVolumes::new(h, Kernel::WendlandC2, periodic_box).unwrap();
    let mut model = fluid(volumes, Space::Periodic(periodic_box), h);
    model.viscosity = 0.0;
    model.artificial_viscosity = 0.0;
    let m = masses(&x, &model.volumes, 6);
    let f = model.evaluate(&x, &v, &m).unwrap().pressure_forces;
    let internal = |x: &[Point<2>]| -> f64 {
        let volumes = model.volumes.volumes(x).unwrap();
        volumes
            .iter()
            .zip(&m)
            .map(|(vol, m)| m * model.eos.internal_energy(m / vol))
            .sum()
    };
    let eps = 1e-6;
    let scale = f.iter().map(|f| f.norm()).fold(0.0, f64::max);
    for i in [0, 17, 55, 99] {
        for a in 0..2 {
            let (mut plus, mut minus) = (x.clone(), x.clone());
            plus[i][a] += eps;
            minus[i][a] -= eps;
            let fd = -(internal(&plus) - internal(&minus)) / (2.0 * eps);
            assert!(
                (fd - f[i][a]).abs() < 1e-6 * scale,
                "{i} {a}: {fd} vs {}",
                f[i][a]
            );
        }
    }
}

#[test]
fn volume_rates_are_the_primal_operator_applied_to_the_velocity() {
    // G.3: dV_i/dt = Σ_j ∂V_i/∂x_j · v_j, against a central difference along the velocity.
    let (x, v) = jittered(12, 1.0, 7);
    let h = 0.25;
    let check = |volumes: &dyn Fn(&[Point<2>]) -> Vec<f64>, rates: Vec<f64>| {
        let eps = 1e-6;
        let plus: Vec<Point<2>> = x.iter().zip(&v).map(|(x, v)| x + v * eps).collect();
        let minus: Vec<Point<2>> = x.iter().zip(&v).map(|(x, v)| x - v * eps).collect();
        let (vp, vm) = (volumes(&plus), volumes(&minus));
        let scale = rates.iter().map(|r| r.abs()).fold(0.0, f64::max);
        for i in 0..x.len() {
            let fd = (vp[i] - vm[i]) / (2.0 * eps);
            assert!(
                (fd - rates[i]).abs() < 1e-6 * scale,
                "{i}: {fd} vs {}",
                rates[i]
            );
        }
    };
    let periodic = PeriodicSphVolumes::new(h, Kernel::WendlandC2, PeriodicBox::unit()).unwrap();
    let rates = periodic.sensitivities(&x).unwrap().node_derivatives.apply_vector(&v);
    check(&|p| periodic.volumes(p).unwrap(), rates);
    let free = SphVolumes::new(h, Kernel::WendlandC2).unwrap();
    let rates = free.sensitivities(&x).unwrap().node_derivatives.apply_vector(&v);
    check(&|p| VolumeFunction::<2>::volumes(&free, p).unwrap(), rates);
}

/// The largest relative error of the viscous acceleration of `v = (sin 2πy, 0)` against
/// `−4π²ν v` on an `m × m` lattice with `h = 3/m`.
fn shear_error(m: usize, form: ViscousForm) -> f64 {
    let x: Vec<Point<2>> = (0..m * m)
        .map(|k| {
            Point::<2>::new(
                ((k % m) as f64 + 0.5) / m as f64,
                ((k / m) as f64 + 0.5) / m as f64,
            )
        })
        .collect();
    let v: Vec<Point<2>> = x
        .iter()
        .map(|x| Point::<2>::new((2.0 * PI * x[1]).sin(), 0.0))
        .collect();
    let h = 3.0 / m as f64;
    let periodic_box = PeriodicBox::unit();
    let volumes = PeriodicSphVolumes::new(h, Kernel::WendlandC2, periodic_box).unwrap();
    let mut model = fluid(volumes, Space::Periodic(periodic_box), h);
    model.viscosity = 0.1;
    model.viscous_form = form;
    model.artificial_viscosity = 0.0;
    let masses: Vec<f64> = model.volumes.volumes(&x).unwrap();
    let e = model.evaluate(&x, &v, &masses).unwrap();
    let mut worst = 0.0_f64;
    for i in 0..x.len() {
        let a = e.viscous_forces[i] / masses[i];
        let exact = -4.0 * PI * PI * model.viscosity * v[i];
        worst = worst.max((a - exact).norm() / (4.0 * PI * PI * model.viscosity));
    }
    worst
}

#[test]
fn the_viscous_force_is_the_laplacian_of_a_shear_flow() {
    // Both forms tend to ν∇²v for a divergence-free v = (sin 2πy, 0): a = −4π²ν v on a
    // lattice with h = 3Δx. A wrong factor (D+2 for 2(D+2), 1 for 2) or sign is 50 % off.
    let morris = shear_error(40, ViscousForm::Morris);
    assert!(morris < 0.03, "Morris: {morris}");
    // The central form's fourth moments are anisotropic on a square lattice: 13 % low at
    // h = 3Δx at every resolution (dynamics module doc).
    let central = shear_error(40, ViscousForm::Central);
    assert!((0.08..0.18).contains(&central), "central: {central}");
}

/// `max_i |a_i − b_i| / max_i |b_i|` over the points.
fn relative_difference(a: &[Point<2>], b: &[Point<2>]) -> f64 {
    let scale = b.iter().map(|b| b.norm()).fold(0.0, f64::max);
    a.iter().zip(b).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max) / scale
}

fn assert_same_evaluation(pairs: &Evaluation<2>, general: &Evaluation<2>, what: &str) {
    let scalar = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .map(|(a, b)| (a - b).abs() / b.abs().max(1e-300))
            .fold(0.0, f64::max)
    };
    assert!(
        scalar(&pairs.volumes, &general.volumes) < 1e-13,
        "{what}: volumes"
    );
    assert!(
        scalar(&pairs.densities, &general.densities) < 1e-13,
        "{what}: densities"
    );
    let forces = [
        (&pairs.pressure_forces, &general.pressure_forces, "pressure"),
        (&pairs.viscous_forces, &general.viscous_forces, "viscous"),
        (
            &pairs.total_volume_gradient,
            &general.total_volume_gradient,
            "∂V_tot/∂x",
        ),
    ];
    for (a, b, name) in forces {
        let d = relative_difference(a, b);
        assert!(d < 1e-12, "{what}: {name} forces differ by {d:e}");
    }
    let d = (pairs.dissipation - general.dissipation).abs() / general.dissipation.abs();
    assert!(d < 1e-11, "{what}: dissipation differs by {d:e}");
    let scale = general.heating.iter().map(|q| q.abs()).fold(0.0, f64::max);
    let d = pairs
        .heating
        .iter()
        .zip(&general.heating)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(d < 1e-11 * scale, "{what}: heating differs by {d:e}");
    assert_eq!(pairs.energies.len(), general.energies.len());
    assert!(
        scalar(&pairs.pressures, &general.pressures) < 1e-12,
        "{what}: pressures"
    );
    assert!(
        scalar(&pairs.sound_speeds, &general.sound_speeds) < 1e-12,
        "{what}: sound speeds"
    );
}

#[test]
fn the_pair_evaluation_on_a_reused_neighbour_list_is_the_sparse_one() {
    // Fluid::evaluate_with (pair by pair, a neighbour list of radius h + s reused while no
    // particle has moved s/2) against Fluid::evaluate (the sparse ∂V/∂X): periodic and free,
    // each viscous form with artificial viscosity; at the build positions, after a move small
    // enough to keep the list, and after one that forces a rebuild.
    let (x, v) = jittered(14, 1.0, 3);
    let h = 3.0 / 14.0 * 0.9;
    let periodic_box = PeriodicBox::unit();
    for form in [ViscousForm::Central, ViscousForm::Morris] {
        let periodic = Fluid {
            viscous_form: form,
            ..fluid(
                PeriodicSphVolumes::new(h, Kernel::WendlandC2, periodic_box).unwrap(),
                Space::Periodic(periodic_box),
                h,
            )
        };
        let free = Fluid {
            viscous_form: form,
            ..fluid(
                SphVolumes::new(h, Kernel::WendlandC2).unwrap(),
                Space::Free,
                h,
            )
        };
        let m = masses(&x, &periodic.volumes, 4);
        let mut list = None;
        let e = periodic.evaluate_with(&mut list, &x, &v, &m).unwrap();
        assert_same_evaluation(&e, &periodic.evaluate(&x, &v, &m).unwrap(), "periodic");
        let skin = list.as_ref().unwrap().skin();
        assert!((skin - meshless::hydro::pairs::SKIN_RATIO * h).abs() < 1e-15);
        // Every particle moves by 0.45 s (kept), then by 0.6 s more (rebuilt).
        let mut rng = SplitMix64::new(9);
        let mut moved = x.clone();
        for (step, builds) in [(0.45, 1), (0.6, 2)] {
            for y in &mut moved {
                let angle = 2.0 * PI * rng.next_f64();
                *y += Point::<2>::new(angle.cos(), angle.sin()) * (step * skin);
            }
            let e = periodic.evaluate_with(&mut list, &moved, &v, &m).unwrap();
            assert_eq!(list.as_ref().unwrap().builds(), builds);
            let general = periodic.evaluate(&moved, &v, &m).unwrap();
            assert_same_evaluation(&e, &general, "periodic, moved");
        }
        let mut list = None;
        let e = free.evaluate_with(&mut list, &x, &v, &m).unwrap();
        assert_same_evaluation(&e, &free.evaluate(&x, &v, &m).unwrap(), "free");
        // The pair forces still sum to zero and exert no torque in free space.
        let f = e.total_forces();
        let scale: f64 = f.iter().map(|f| f.norm()).sum();
        assert!(f.iter().sum::<Point<2>>().norm() < 1e-13 * scale);
        let torque: f64 = x.iter().zip(&f).map(|(x, f)| x[0] * f[1] - x[1] * f[0]).sum();
        if form == ViscousForm::Central {
            assert!(torque.abs() < 1e-13 * scale, "Σ x × F = {torque}");
        }
    }
}

/// SPH volumes that hide their pair structure, so that Fluid::evaluate_with takes the sparse
/// path.
struct Sparse<V>(V);

impl<V: VolumeFunction<2>> VolumeFunction<2> for Sparse<V> {
    fn volumes(&self, points: &[Point<2>]) -> meshless::Result<Vec<f64>> {
        self.0.volumes(points)
    }
    fn sensitivities(
        &self,
        points: &[Point<2>],
    ) -> meshless::Result<meshless::volume::VolumeSensitivities<2>> {
        self.0.sensitivities(points)
    }
}

#[test]
fn a_run_on_the_pair_path_follows_the_sparse_path() {
    // 200 leapfrog steps of a jittered periodic cloud with viscosity, artificial viscosity and
    // shifting, with the pair evaluation and with the sparse one: the trajectories agree to
    // round-off, and the neighbour list was rebuilt only now and then.
    let (x, v) = jittered(16, 1.0, 5);
    let h = 3.0 / 16.0;
    let periodic_box = PeriodicBox::unit();
    let volumes = PeriodicSphVolumes::new(h, Kernel::WendlandC2, periodic_box).unwrap();
    let m = masses(&x, &volumes, 6);
    let state = State {
        positions: x,
        velocities: v,
        masses: m,
        energies: Vec::new(),
    };
    let with_pairs = Fluid {
        shifting: 1e-4,
        ..fluid(volumes.clone(), Space::Periodic(periodic_box), h)
    };
    let sparse = Fluid {
        volumes: Sparse(volumes),
        eos: with_pairs.eos,
        space: with_pairs.space,
        kernel: with_pairs.kernel,
        h,
        viscosity: with_pairs.viscosity,
        viscous_form: with_pairs.viscous_form,
        artificial_viscosity: with_pairs.artificial_viscosity,
        shifting: with_pairs.shifting,
        artificial_conductivity: 0.0,
    };
    assert!(with_pairs.sph_pairs().is_some() && sparse.sph_pairs().is_none());
    let mut a = Simulation::new(with_pairs, state.clone()).unwrap();
    let mut b = Simulation::new(sparse, state).unwrap();
    for _ in 0..200 {
        a.step(2e-3).unwrap();
        b.step(2e-3).unwrap();
    }
    let builds = a.pairs.as_ref().unwrap().builds();
    assert!((2..100).contains(&builds), "{builds} builds");
    assert!(b.pairs.is_none());
    let dx = relative_difference(&a.state.positions, &b.state.positions);
    let dv = relative_difference(&a.state.velocities, &b.state.velocities);
    assert!(
        dx < 1e-11 && dv < 1e-9,
        "positions {dx:e}, velocities {dv:e}"
    );
    assert!((a.dissipated - b.dissipated).abs() < 1e-9 * b.dissipated.abs());
}

fn periodic_random(particles: usize, steps: usize) -> HydroSetup {
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../examples/hydro-periodic-random.toml"),
    )
    .unwrap();
    let table: toml::Table = toml::from_str(&text).unwrap();
    let mut setup: HydroSetup = table["hydro"].clone().try_into().unwrap();
    setup.particles = particles;
    setup.steps = Some(steps);
    setup
}

#[test]
fn momentum_is_conserved_over_a_thousand_steps_in_a_periodic_box() {
    // examples/hydro-periodic-random.toml at 12² particles: 1 000 steps, random velocities,
    // viscosity on; the acceptance bound of issue 14 is 1e-12 relative.
    let setup = periodic_random(144, 1000);
    assert_eq!(setup.boundary, Boundary::Periodic);
    let report = run_hydro::<2>(&setup, &Silent, |_| Ok(())).unwrap();
    assert_eq!(report.steps, 1000);
    assert!(report.momentum_error < 1e-12, "{report:?}");
    // Angular momentum is not conserved in a periodic box: it is not reported.
    assert_eq!(report.angular_momentum_error, None);
}

#[test]
fn a_free_cluster_conserves_momentum_and_angular_momentum_over_a_thousand_steps() {
    let mut setup = periodic_random(144, 1000);
    setup.boundary = Boundary::Free;
    setup.speed = 0.2;
    setup.reynolds = Some(10.0);
    setup.artificial_viscosity = 0.2;
    setup.viscous_form = ViscousForm::Central;
    let report = run_hydro::<2>(&setup, &Silent, |_| Ok(())).unwrap();
    assert!(report.momentum_error < 1e-12, "{report:?}");
    let angular = report.angular_momentum_error.unwrap();
    assert!(angular < 1e-12, "{report:?}");
    assert!(
        angular > 0.0 || report.momentum_error > 0.0,
        "nothing was measured"
    );
}

#[test]
fn the_energy_error_of_the_leapfrog_falls_like_the_square_of_the_step() {
    // Inviscid, fixed steps: the energy error of the symplectic leapfrog is O(Δt²).
    let error = |dt: f64| {
        let mut setup = periodic_random(144, 1);
        setup.reynolds = None;
        setup.artificial_viscosity = 0.0;
        setup.steps = None;
        setup.end_time = Some(0.08);
        setup.time_step = Some(dt);
        run_hydro::<2>(&setup, &Silent, |_| Ok(())).unwrap().energy_error
    };
    let (coarse, fine) = (error(2e-3), error(1e-3));
    let ratio = coarse / fine;
    assert!(
        (3.2..5.0).contains(&ratio),
        "{coarse:.3e} / {fine:.3e} = {ratio}"
    );
    assert!(coarse < 1e-2, "{coarse}");
}

#[test]
fn masses_are_density_times_volume_and_the_initial_density_is_returned() {
    // m_i = ρ_i V_i(X) exactly: the first evaluation gives back the prescribed densities.
    let setup = HydroSetup::taylor_green(2, 400, 100.0, 0.01);
    let mut start = (Vec::new(), Vec::new());
    run_hydro::<2>(&setup, &Silent, |frame| {
        if frame.index == 0 {
            start = (frame.positions.to_vec(), frame.densities.to_vec());
        }
        Ok(())
    })
    .unwrap();
    let eos = setup.equation_of_state();
    assert_eq!(start.0.len(), 400);
    for (k, (x, rho)) in start.0.iter().zip(&start.1).enumerate() {
        let p = 0.25 * ((4.0 * PI * x[0]).cos() + (4.0 * PI * x[1]).cos());
        let exact = eos.density_at(p).unwrap();
        assert!((rho - exact).abs() < 1e-14, "{k}: {rho} vs {exact}");
    }
}

#[test]
fn taylor_green_decays_at_the_viscous_rate_at_small_size() {
    // The Taylor–Green vortex (the README's hydrodynamics section; PySPH's benchmark case),
    // 30², Re = 100, to t = 0.2: the maximum speed follows e^{−8π²t/Re} (0.854). Twice the
    // viscosity would give 0.729 (15 % off), none 1.0 (17 % off).
    let setup = HydroSetup::taylor_green(2, 900, 100.0, 0.2);
    let report = run_hydro::<2>(&setup, &Silent, |_| Ok(())).unwrap();
    let error = report.max_speed_error.unwrap();
    assert!(error < 0.03, "{report:?}");
    assert!(report.momentum_error < 1e-12, "{report:?}");
}

#[test]
fn taylor_green_in_3d_decays_at_the_viscous_rate_with_dimension_free_shifting() {
    // The z-independent Taylor–Green vortex on a 10³ lattice, Re = 100, to t = 0.2, with the
    // example's shifting α_s = 0.1: 0.5 % off (measured). With the 2-D shift α_s ∂V_tot/∂x_i
    // unscaled, the same run was 14.7 % off (the shift being a spacing too short in 3-D);
    // at 24³ to t = 1, 1.6 % against 48 % (README).
    let setup = HydroSetup {
        shifting: 0.1,
        ..HydroSetup::taylor_green(3, 1000, 100.0, 0.2)
    };
    let report = run_hydro::<3>(&setup, &Silent, |_| Ok(())).unwrap();
    assert_eq!(report.particles, 1000);
    let error = report.max_speed_error.unwrap();
    assert!(error < 0.03, "{report:?}");
    assert!(report.momentum_error < 1e-12, "{report:?}");
}

#[test]
fn checkpoints_land_on_their_times_and_match_a_run_that_ends_there() {
    // A run to t = 0.2 with checkpoints at 0.1 and 0.2 records, at 0.1, the maximum speed of a
    // run that ends at 0.1 (the same steps), and at 0.2 the end report's.
    let short = run_hydro::<2>(
        &HydroSetup::taylor_green(2, 400, 100.0, 0.1),
        &Silent,
        |_| Ok(()),
    )
    .unwrap();
    let setup = HydroSetup {
        checkpoints: vec![0.1, 0.2],
        ..HydroSetup::taylor_green(2, 400, 100.0, 0.2)
    };
    let long = run_hydro::<2>(&setup, &Silent, |_| Ok(())).unwrap();
    assert_eq!(long.checkpoints.len(), 2, "{long:?}");
    let (first, last) = (&long.checkpoints[0], &long.checkpoints[1]);
    assert_eq!((first.time, last.time), (0.1, 0.2));
    assert_eq!(first.steps, short.steps);
    assert!((first.max_speed_ratio - short.max_speed_ratio).abs() < 1e-14);
    assert_eq!(first.max_speed_error, short.max_speed_error);
    assert_eq!(last.steps, long.steps);
    assert_eq!(last.max_speed_ratio, long.max_speed_ratio);
    assert!(first.max_speed_ratio > last.max_speed_ratio);
    // Without checkpoints the report has none.
    assert!(short.checkpoints.is_empty());
}

#[test]
fn bad_settings_name_their_key() {
    let key = |setup: HydroSetup| match setup.validate() {
        Err(Error::InvalidSetting { key, .. }) => key,
        other => panic!("{other:?}"),
    };
    let tg = || HydroSetup::taylor_green(2, 400, 100.0, 1.0);
    assert_eq!(
        key(HydroSetup {
            dimension: 4,
            ..tg()
        }),
        "dimension"
    );
    assert_eq!(
        key(HydroSetup {
            particles: 9,
            ..tg()
        }),
        "particles"
    );
    assert_eq!(
        key(HydroSetup {
            reynolds: Some(-1.0),
            ..tg()
        }),
        "reynolds"
    );
    assert_eq!(
        key(HydroSetup {
            sound_speed: Some(f64::NAN),
            ..tg()
        }),
        "sound_speed"
    );
    assert_eq!(
        key(HydroSetup {
            courant: 0.0,
            ..tg()
        }),
        "courant"
    );
    assert_eq!(
        key(HydroSetup {
            gamma: Some(1.0),
            ..tg()
        }),
        "gamma"
    );
    assert_eq!(
        key(HydroSetup {
            artificial_viscosity: -0.1,
            ..tg()
        }),
        "artificial_viscosity"
    );
    assert_eq!(
        key(HydroSetup {
            steps: Some(10),
            ..tg()
        }),
        "steps"
    );
    assert_eq!(
        key(HydroSetup {
            end_time: None,
            ..tg()
        }),
        "end_time"
    );
    assert_eq!(
        key(HydroSetup {
            boundary: Boundary::Free,
            ..tg()
        }),
        "flow"
    );
    assert_eq!(
        key(HydroSetup {
            smoothing_ratio: 8.0,
            ..tg()
        }),
        "smoothing_ratio"
    );
    assert_eq!(key(HydroSetup { frames: 0, ..tg() }), "frames");
    for bad in [vec![0.5, 0.5], vec![-0.1], vec![f64::NAN], vec![0.5, 2.0]] {
        assert_eq!(
            key(HydroSetup {
                checkpoints: bad,
                ..tg()
            }),
            "checkpoints"
        );
    }
    assert_eq!(
        key(HydroSetup {
            shifting: -1.0,
            ..tg()
        }),
        "shifting"
    );
    assert_eq!(
        key(HydroSetup {
            flow: Flow::Random,
            end_time: None,
            steps: Some(0),
            ..tg()
        }),
        "steps"
    );
    // A wrong dimension for the instantiation is refused too.
    assert!(matches!(
        run_hydro::<3>(&tg(), &Silent, |_| Ok(())),
        Err(Error::InvalidSetting {
            key: "dimension",
            ..
        })
    ));
}

fn ideal_gas() -> EquationOfState {
    EquationOfState {
        kind: EquationOfStateKind::IdealGas,
        gamma: 1.4,
        ..eos()
    }
}

/// Specific internal energies in `[1, 2)`.
fn random_energies(n: usize, seed: u64) -> Vec<f64> {
    let mut rng = SplitMix64::new(seed);
    (0..n).map(|_| 1.0 + rng.next_f64()).collect()
}

#[test]
fn the_ideal_gas_energy_equation_is_compatible_with_the_pressure_force() {
    // m_i de_i/dt = −P_i Σ_j ∂V_i/∂x_j · v_j + q_i (dynamics module doc):
    // (1) Σ_i v_i · Σ_j P_j ∂V_j/∂x_i = Σ_i P_i (∂V/∂X v)_i to round-off (the same double sum),
    //     and Σ_i q_i = −Σ_i v_i · F^ν_i, so H = Σ ½m|v|² + m e is conserved semi-discretely;
    // (2) the adiabatic energy e_i = A_i ρ_i^{γ−1}/(γ−1) that the step carries along the drift
    //     has exactly that rate: a central difference of m_i e_i along x + εv;
    // (3) the pair path gives the sparse path's heating, pressures and sound speeds.
    let (x, v) = jittered(12, 1.0, 11);
    let h = 0.25;
    let periodic_box = PeriodicBox::unit();
    let volumes = PeriodicSphVolumes::new(h, Kernel::WendlandC2, periodic_box).unwrap();
    let mut model = fluid(volumes, Space::Periodic(periodic_box), h);
    model.eos = ideal_gas();
    let m = masses(&x, &model.volumes, 12);
    let e = random_energies(x.len(), 13);
    let eval = model.evaluate_thermo(&x, &v, &m, Thermo::Energies(&e)).unwrap();
    assert_eq!(eval.energies, e);
    for (i, e) in e.iter().enumerate() {
        let p = 0.4 * eval.densities[i] * e;
        assert!((eval.pressures[i] - p).abs() < 1e-14 * p);
        assert!((eval.sound_speeds[i] - (1.4 * 0.4 * e).sqrt()).abs() < 1e-14);
    }
    let rates = model
        .volumes
        .sensitivities(&x)
        .unwrap()
        .node_derivatives
        .apply_vector(&v);
    let work: f64 = v.iter().zip(&eval.pressure_forces).map(|(v, f)| v.dot(f)).sum();
    let compression: f64 = eval.pressures.iter().zip(&rates).map(|(p, r)| p * r).sum();
    let scale: f64 = eval.pressures.iter().zip(&rates).map(|(p, r)| (p * r).abs()).sum();
    assert!(
        (work - compression).abs() < 1e-13 * scale,
        "{work} vs {compression}"
    );
    let viscous_work: f64 = v.iter().zip(&eval.viscous_forces).map(|(v, f)| v.dot(f)).sum();
    let heat: f64 = eval.heating.iter().sum();
    assert!(heat > 0.0 && (heat + viscous_work).abs() < 1e-13 * heat);
    assert!((heat - eval.dissipation).abs() < 1e-13 * heat);

    let entropies: Vec<f64> = e
        .iter()
        .zip(&eval.densities)
        .map(|(e, r)| 0.4 * e / r.powf(0.4))
        .collect();
    let internal = |eps: f64| -> Vec<f64> {
        let y: Vec<Point<2>> = x.iter().zip(&v).map(|(x, v)| x + v * eps).collect();
        let at = model
            .evaluate_thermo(&y, &v, &m, Thermo::Entropies(&entropies))
            .unwrap();
        at.energies.iter().zip(&m).map(|(e, m)| e * m).collect()
    };
    let eps = 1e-6;
    let (plus, minus) = (internal(eps), internal(-eps));
    let rate_scale = eval
        .pressures
        .iter()
        .zip(&rates)
        .map(|(p, r)| (p * r).abs())
        .fold(0.0, f64::max);
    for i in 0..x.len() {
        let fd = (plus[i] - minus[i]) / (2.0 * eps);
        let exact = -eval.pressures[i] * rates[i];
        assert!(
            (fd - exact).abs() < 1e-6 * rate_scale,
            "{i}: {fd} vs {exact}"
        );
    }

    let mut list = None;
    let pairs = model
        .evaluate_with_thermo(&mut list, &x, &v, &m, Thermo::Energies(&e))
        .unwrap();
    assert!(list.is_some());
    assert_same_evaluation(&pairs, &eval, "ideal gas");
}

#[test]
fn an_ideal_gas_without_its_energies_is_refused_by_name() {
    let (x, v) = jittered(8, 1.0, 3);
    let h = 0.3;
    let periodic_box = PeriodicBox::unit();
    let volumes = PeriodicSphVolumes::new(h, Kernel::WendlandC2, periodic_box).unwrap();
    let mut model = fluid(volumes, Space::Periodic(periodic_box), h);
    model.eos = ideal_gas();
    let m = masses(&x, &model.volumes, 4);
    for result in [
        model.evaluate(&x, &v, &m),
        model.evaluate_thermo(&x, &v, &m, Thermo::Energies(&[1.0])),
        model.evaluate_with(&mut None, &x, &v, &m),
    ] {
        assert!(
            matches!(
                result,
                Err(Error::InvalidSetting {
                    key: "equation_of_state",
                    ..
                })
            ),
            "{result:?}"
        );
    }
    let state = State {
        positions: x,
        velocities: v,
        masses: m,
        energies: Vec::new(),
    };
    assert!(matches!(
        Simulation::new(model, state),
        Err(Error::InvalidSetting {
            key: "equation_of_state",
            ..
        })
    ));
}

fn ideal_gas_random(particles: usize, steps: usize) -> HydroSetup {
    HydroSetup {
        equation_of_state: EquationOfStateKind::IdealGas,
        gamma: Some(1.4),
        ..periodic_random(particles, steps)
    }
}

#[test]
fn the_ideal_gas_conserves_energy_to_second_order_and_momentum_to_round_off() {
    // Inviscid, fixed steps: the step is the symplectic leapfrog of H(X) (the adiabatic part
    // integrated exactly along the drift), so the energy error is O(Δt²).
    let error = |dt: f64, artificial: f64| {
        let mut setup = ideal_gas_random(144, 1);
        setup.reynolds = None;
        setup.artificial_viscosity = artificial;
        setup.steps = None;
        setup.end_time = Some(0.08);
        setup.time_step = Some(dt);
        run_hydro::<2>(&setup, &Silent, |_| Ok(())).unwrap()
    };
    let (coarse, fine) = (error(2e-3, 0.0), error(1e-3, 0.0));
    let ratio = coarse.energy_error / fine.energy_error;
    assert!(
        (3.2..5.0).contains(&ratio),
        "{:.3e} / {:.3e} = {ratio}",
        coarse.energy_error,
        fine.energy_error
    );
    assert!(coarse.energy_error < 1e-2, "{coarse:?}");
    // With artificial viscosity (α = 1, which takes 75 % of the kinetic energy by t = 0.08)
    // its heat goes into e with each kick's time-centred velocity and the pressure forces
    // follow the heated energies, so the energy error is second order too (it was first order,
    // 6.1e-2 → 2.9e-2 of K(0), with the velocities of the force evaluation).
    let (coarse, fine) = (error(2e-3, 1.0), error(1e-3, 1.0));
    let ratio = coarse.energy_error / fine.energy_error;
    eprintln!(
        "artificial viscosity: energy error {:.3e} → {:.3e}, ratio {ratio:.2}",
        coarse.energy_error, fine.energy_error
    );
    assert!(coarse.energy_error < 1e-2, "{coarse:?}");
    assert!((3.0..5.0).contains(&ratio), "{ratio}");
    assert!(coarse.momentum_error < 1e-13 && fine.momentum_error < 1e-13);
    // Momentum to round-off over 1 000 steps, with viscosity and artificial viscosity.
    let mut setup = ideal_gas_random(144, 1000);
    setup.artificial_viscosity = 1.0;
    let report = run_hydro::<2>(&setup, &Silent, |_| Ok(())).unwrap();
    assert!(report.momentum_error < 1e-12, "{report:?}");
    // And angular momentum too in a free cluster with the central viscous form.
    // (A gentle gas, c₀ = 1: a free cluster of gas expands.)
    setup.boundary = Boundary::Free;
    setup.speed = 0.2;
    setup.sound_speed = Some(1.0);
    setup.viscous_form = ViscousForm::Central;
    let report = run_hydro::<2>(&setup, &Silent, |_| Ok(())).unwrap();
    assert!(report.momentum_error < 1e-12, "{report:?}");
    assert!(report.angular_momentum_error.unwrap() < 1e-12, "{report:?}");
}

#[test]
fn a_uniform_ideal_gas_at_rest_stays_uniform() {
    // A lattice at rest with one density and one energy: every force cancels by symmetry, so
    // velocities, densities and energies keep their values to round-off.
    let setup = HydroSetup {
        flow: Flow::Rest,
        artificial_viscosity: 1.0,
        ..ideal_gas_random(400, 50)
    };
    let mut first = (Vec::new(), Vec::new());
    let mut last = (Vec::new(), Vec::new(), Vec::new());
    let report = run_hydro::<2>(&setup, &Silent, |frame| {
        if frame.index == 0 {
            first = (frame.densities.to_vec(), frame.energies.to_vec());
        }
        last = (
            frame.densities.to_vec(),
            frame.energies.to_vec(),
            frame.velocities.to_vec(),
        );
        Ok(())
    })
    .unwrap();
    assert_eq!(report.steps, 50);
    assert_eq!(first.1.len(), 400);
    let e0 = first.1[0];
    assert!(e0 > 0.0);
    for i in 0..400 {
        assert!((last.0[i] - first.0[i]).abs() < 1e-12, "density {i}");
        assert!((last.1[i] - e0).abs() < 1e-12 * e0, "energy {i}");
        assert!(last.2[i].norm() < 1e-12, "velocity {i}: {:?}", last.2[i]);
    }
}

fn sod(particles: usize) -> HydroSetup {
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/sod.toml"),
    )
    .unwrap();
    let table: toml::Table = toml::from_str(&text).unwrap();
    let mut setup: HydroSetup = table["hydro"].clone().try_into().unwrap();
    setup.particles = particles;
    setup
}

#[test]
fn sod_starts_on_the_exact_data_and_its_density_error_falls_with_resolution() {
    // examples/sod.toml (the periodic double tube, h = 4Δx) at 50² and 100² to t = 0.1:
    // measured L¹ density errors 0.0373 and 0.0219 (rate 0.77; SPH gets about first order).
    let setup = sod(2500);
    let problem = RiemannProblem::sod(1.4);
    let report = run_hydro::<2>(&setup, &Silent, |frame| {
        if frame.index == 0 {
            for (x, (rho, e)) in
                frame.positions.iter().zip(frame.densities.iter().zip(frame.energies))
            {
                let s = problem.double_tube(x[0], 0.0).unwrap();
                assert!((rho - s.density).abs() < 1e-13 * s.density);
                assert!((0.4 * rho * e - s.pressure).abs() < 1e-13);
            }
        }
        Ok(())
    })
    .unwrap();
    let fine = run_hydro::<2>(&sod(10_000), &Silent, |_| Ok(())).unwrap();
    let (a, b) = (
        report.density_l1_error.unwrap(),
        fine.density_l1_error.unwrap(),
    );
    assert!(b < 0.8 * a && b < 0.03, "L¹ density error {a} → {b}");
    assert!((report.end_time - 0.1).abs() < 1e-12);
    for r in [&report, &fine] {
        assert!(r.momentum_error < 1e-12, "{r:?}");
        assert!(r.energy_error < 3e-3, "{r:?}");
        assert_eq!(r.max_speed_error, None);
        assert_eq!(r.velocity_l1_error, None);
    }
}

#[test]
fn the_gresho_vortex_stays_close_to_its_stationary_state_at_small_size() {
    // The pressure of the Gresho profile balances it: P̂' = v̂²/r (a central difference), and
    // it is continuous at r = 0.2 and 0.4.
    for r in [0.05, 0.15, 0.25, 0.35, 0.45] {
        let eps = 1e-6;
        let dp = (gresho_profile(r + eps).1 - gresho_profile(r - eps).1) / (2.0 * eps);
        let v = gresho_profile(r).0;
        assert!((dp - v * v / r).abs() < 1e-6, "r = {r}");
    }
    for r in [0.2, 0.4] {
        let (a, b) = (gresho_profile(r - 1e-12), gresho_profile(r + 1e-12));
        assert!((a.0 - b.0).abs() < 1e-9 && (a.1 - b.1).abs() < 1e-9);
    }
    // examples/gresho.toml at 30² to t = 0.5: measured velocity L¹ error 0.06 (a vortex
    // without its pressure, or with the wrong sign of the pressure force, flies apart).
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/gresho.toml"),
    )
    .unwrap();
    let table: toml::Table = toml::from_str(&text).unwrap();
    let mut setup: HydroSetup = table["hydro"].clone().try_into().unwrap();
    setup.particles = 900;
    setup.end_time = Some(0.5);
    let report = run_hydro::<2>(&setup, &Silent, |_| Ok(())).unwrap();
    let error = report.velocity_l1_error.unwrap();
    assert!(error < 0.1, "{report:?}");
    assert!(report.momentum_error < 1e-12, "{report:?}");
    assert_eq!(report.density_l1_error, None);
}

#[test]
fn bad_ideal_gas_settings_name_their_key() {
    let key = |setup: HydroSetup| match setup.validate() {
        Err(Error::InvalidSetting { key, .. }) => key,
        other => panic!("{other:?}"),
    };
    let barotropic = HydroSetup {
        equation_of_state: EquationOfStateKind::Tait,
        ..sod(400)
    };
    assert_eq!(key(barotropic), "equation_of_state");
    assert_eq!(
        key(HydroSetup {
            flow: Flow::Gresho,
            equation_of_state: EquationOfStateKind::Isentropic,
            ..sod(400)
        }),
        "equation_of_state"
    );
    assert_eq!(
        key(HydroSetup {
            boundary: Boundary::Free,
            ..sod(400)
        }),
        "boundary"
    );
    assert_eq!(
        key(HydroSetup {
            end_time: Some(0.2),
            ..sod(400)
        }),
        "end_time"
    );
    assert_eq!(
        key(HydroSetup {
            end_time: None,
            steps: Some(10),
            ..sod(400)
        }),
        "steps"
    );
    assert_eq!(
        key(HydroSetup {
            gamma: Some(1.0),
            ..sod(400)
        }),
        "gamma"
    );
    assert!(sod(400).validate().is_ok());
}

#[test]
fn a_kick_with_its_centred_heat_conserves_energy_exactly() {
    // Evaluation::kick_heating: over a kick v' = v + τF/m, ½m|v'|² − ½m|v|² = τ F·v̄ with
    // v̄ = ½(v + v'), and τ Σ q̄ cancels the viscous part of it, so the kinetic energy change
    // minus the pressure work τ Σ F_p·v̄ plus the heat is zero to round-off, for any τ; at
    // v̄ = v the heat is the evaluation's q_i (both paths).
    let (x, v) = jittered(12, 1.0, 21);
    let h = 0.25;
    let periodic_box = PeriodicBox::unit();
    let volumes = PeriodicSphVolumes::new(h, Kernel::WendlandC2, periodic_box).unwrap();
    let mut model = fluid(volumes, Space::Periodic(periodic_box), h);
    model.eos = ideal_gas();
    model.artificial_viscosity = 1.0;
    let m = masses(&x, &model.volumes, 22);
    let e = random_energies(x.len(), 23);
    let sparse = model.evaluate_thermo(&x, &v, &m, Thermo::Energies(&e)).unwrap();
    let pairs = model
        .evaluate_with_thermo(&mut None, &x, &v, &m, Thermo::Energies(&e))
        .unwrap();
    for eval in [&sparse, &pairs] {
        assert_eq!(eval.viscous_pairs.len(), x.len());
        let scale = eval.heating.iter().map(|q| q.abs()).fold(0.0, f64::max);
        for (a, b) in eval.kick_heating(&v).iter().zip(&eval.heating) {
            assert!((a - b).abs() < 1e-13 * scale, "{a} vs {b}");
        }
        let forces = eval.total_forces();
        for tau in [1e-3, 0.05] {
            let after: Vec<Point<2>> = v
                .iter()
                .zip(&forces)
                .zip(&m)
                .map(|((v, f), m)| v + f * (tau / m))
                .collect();
            let mid: Vec<Point<2>> = v.iter().zip(&after).map(|(a, b)| (a + b) * 0.5).collect();
            let kinetic: f64 = (0..x.len())
                .map(|i| 0.5 * m[i] * (after[i].norm_squared() - v[i].norm_squared()))
                .sum();
            let work: f64 = (0..x.len()).map(|i| tau * eval.pressure_forces[i].dot(&mid[i])).sum();
            let heat: f64 = tau * eval.kick_heating(&mid).iter().sum::<f64>();
            let viscous: f64 = (0..x.len())
                .map(|i| (tau * eval.viscous_forces[i].dot(&mid[i])).abs())
                .sum();
            assert!(viscous > 0.0 && heat != 0.0);
            assert!(
                (kinetic - work + heat).abs() < 1e-13 * viscous,
                "τ = {tau}: {kinetic} − {work} + {heat}"
            );
        }
    }
    // A barotropic law records no pairs (its dissipated work needs only Σ F^ν·v̄).
    model.eos = eos();
    let eval = model.evaluate(&x, &v, &m).unwrap();
    assert!(eval.viscous_pairs.is_empty());
}
