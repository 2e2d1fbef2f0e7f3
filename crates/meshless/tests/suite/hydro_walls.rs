//! Reflecting walls for the Lagrangian hydrodynamics (`boundary = "walls"`): the ghost volumes
//! against their derivatives and the energy, a gas at rest in a closed box, a point-symmetric
//! random state, Sod's tube between walls, and bad input.

use meshless::cloud::SplitMix64;
use meshless::hydro::{
    run_hydro, Boundary, EquationOfState, EquationOfStateKind, Flow, Fluid, HydroSetup, Simulation,
    Space, State, Thermo, ViscousForm,
};
use meshless::kernel::Kernel;
use meshless::progress::Silent;
use meshless::volume::{VolumeFunction, WallBox, WallSphVolumes};
use meshless::{Error, Point};

use crate::hydro::jittered;

fn gas(sound_speed: f64) -> EquationOfState {
    EquationOfState {
        kind: EquationOfStateKind::IdealGas,
        density: 1.0,
        sound_speed,
        background_pressure: 0.0,
        gamma: 1.4,
    }
}

fn walled(h: f64, artificial: f64) -> Fluid<2, WallSphVolumes<2>> {
    let walls = WallBox::unit();
    Fluid {
        volumes: WallSphVolumes::new(h, Kernel::WendlandC2, walls).unwrap(),
        eos: gas(1.0),
        space: Space::Walls(walls),
        kernel: Kernel::WendlandC2,
        h,
        viscosity: 0.0,
        viscous_form: ViscousForm::Morris,
        artificial_viscosity: artificial,
        shifting: 0.0,
        artificial_conductivity: 0.0,
    }
}

#[test]
fn wall_pressure_forces_are_minus_the_gradient_of_the_energy_and_match_the_sparse_path() {
    // With ghosts the volumes are a function V(X) of the particles (the chain rule through the
    // mirror images): the pair path's pressure forces are −∂U/∂x_i of
    // U = Σ m_i e_i(m_i/V_i) at fixed entropies, by central differences, and the sparse path
    // Σ_j P_j ∂V_j/∂x_i with WallSphVolumes::sensitivities gives them to round-off.
    let (x, v) = jittered(10, 0.0, 5);
    let h = 0.3;
    let model = walled(h, 0.0);
    let mut rng = SplitMix64::new(6);
    let volumes = model.volumes.volumes(&x).unwrap();
    let m: Vec<f64> = volumes.iter().map(|v| v * (1.0 + 0.1 * rng.next_f64())).collect();
    let entropies: Vec<f64> = (0..x.len()).map(|_| 1.0 + rng.next_f64()).collect();
    let pairs = model
        .evaluate_with_thermo(&mut None, &x, &v, &m, Thermo::Entropies(&entropies))
        .unwrap();
    let sparse = model
        .evaluate_thermo(&x, &v, &m, Thermo::Entropies(&entropies))
        .unwrap();
    let scale = pairs.pressure_forces.iter().map(|f| f.norm()).fold(0.0, f64::max);
    for (i, vol) in volumes.iter().enumerate() {
        assert!((pairs.volumes[i] - sparse.volumes[i]).abs() < 1e-14 * vol);
        assert!((pairs.volumes[i] - vol).abs() < 1e-14 * vol);
        let d = (pairs.pressure_forces[i] - sparse.pressure_forces[i]).norm();
        assert!(d < 1e-12 * scale, "{i}: {d:e}");
    }
    let internal = |y: &[Point<2>]| -> f64 {
        let eval = model
            .evaluate_thermo(y, &v, &m, Thermo::Entropies(&entropies))
            .unwrap();
        eval.energies.iter().zip(&m).map(|(e, m)| e * m).sum()
    };
    let eps = 1e-6;
    // Corner, edge and interior particles (the corner ones have three ghosts, their own
    // included).
    for i in [0, 5, 9, 44, 90, 99] {
        for a in 0..2 {
            let (mut plus, mut minus) = (x.clone(), x.clone());
            plus[i][a] += eps;
            minus[i][a] -= eps;
            let fd = -(internal(&plus) - internal(&minus)) / (2.0 * eps);
            let f = pairs.pressure_forces[i][a];
            assert!((fd - f).abs() < 1e-6 * scale, "{i} {a}: {fd} vs {f}");
        }
    }
    // The wall pushes: the pressure forces of the cloud do not sum to zero.
    let total: Point<2> = pairs.pressure_forces.iter().sum();
    assert!(total.norm() > 1e-3 * scale);
    // A uniform lattice at rest whose first column is pushed towards the wall x = 0 (from
    // 0.05 to 0.02): the pressure force on it points inwards, on the others it nearly
    // vanishes.
    let mut y: Vec<Point<2>> = (0..100)
        .map(|k| {
            Point::<2>::new(
                ((k % 10) as f64 + 0.5) / 10.0,
                ((k / 10) as f64 + 0.5) / 10.0,
            )
        })
        .collect();
    let m = model.volumes.volumes(&y).unwrap();
    for p in y.iter_mut().filter(|p| p[0] < 0.1) {
        p[0] = 0.02;
    }
    let a = vec![1.0; y.len()];
    let f = model
        .evaluate_with_thermo(&mut None, &y, &v, &m, Thermo::Entropies(&a))
        .unwrap()
        .pressure_forces;
    for (p, f) in y.iter().zip(&f) {
        if p[0] < 0.1 {
            assert!(f[0] > 0.0, "{p:?}: {f:?}");
        }
    }
}

#[test]
fn a_gas_at_rest_in_a_closed_box_stays_at_rest() {
    // A lattice at rest, one density and energy: the ghosts continue the lattice across every
    // face, so every particle sees an infinite lattice and the forces cancel to round-off.
    let setup = HydroSetup {
        boundary: Boundary::Walls,
        flow: Flow::Rest,
        equation_of_state: EquationOfStateKind::IdealGas,
        artificial_viscosity: 1.0,
        reynolds: Some(10.0),
        steps: Some(50),
        end_time: None,
        ..HydroSetup::taylor_green(2, 400, 10.0, 1.0)
    };
    let mut last = Vec::new();
    let report = run_hydro::<2>(&setup, &Silent, |frame| {
        last = frame.velocities.to_vec();
        Ok(())
    })
    .unwrap();
    assert_eq!(report.steps, 50);
    let speed = last.iter().map(|v| v.norm()).fold(0.0, f64::max);
    // Relative to the sound speed (report.max_speed_ratio is over max c for a start at rest).
    assert!(report.max_speed_ratio < 1e-12, "{report:?} {speed:e}");
    assert!(report.energy_error < 1e-12, "{report:?}");
    assert!(report.density_variation < 1e-12, "{report:?}");
    assert_eq!(report.angular_momentum_error, None);
}

/// A Cartesian `m × m` lattice with random velocities that are point-symmetric about the
/// centre: the particle at `1 − x` moves with `−v`.
fn point_symmetric(m: usize, speed: f64, seed: u64) -> (Vec<Point<2>>, Vec<Point<2>>) {
    let mut rng = SplitMix64::new(seed);
    let n = m * m;
    let x: Vec<Point<2>> = (0..n)
        .map(|k| {
            Point::<2>::new(
                ((k % m) as f64 + 0.5) / m as f64,
                ((k / m) as f64 + 0.5) / m as f64,
            )
        })
        .collect();
    let mut v = vec![Point::<2>::zeros(); n];
    for k in 0..n / 2 {
        let w = Point::<2>::new(
            speed * (2.0 * rng.next_f64() - 1.0),
            speed * (2.0 * rng.next_f64() - 1.0),
        );
        v[k] = w;
        v[n - 1 - k] = -w;
    }
    (x, v)
}

fn symmetric_run(
    dt: f64,
    steps: usize,
    artificial: f64,
) -> (Simulation<2, WallSphVolumes<2>>, f64, f64) {
    let (x, v) = point_symmetric(16, 0.5, 3);
    let model = walled(4.0 / 16.0, artificial);
    let masses: Vec<f64> = model.volumes.volumes(&x).unwrap();
    // ρ = 1, P = 1 (c ≈ 1.18, Mach up to 0.6): strong compressions against the walls.
    let energies = vec![1.0 / 0.4; x.len()];
    let state = State {
        positions: x,
        velocities: v,
        masses,
        energies,
    };
    let mut sim = Simulation::new(model, state).unwrap();
    let (k0, u0) = sim.energy();
    let mut worst: f64 = 0.0;
    let mut com: f64 = 0.0;
    let total: f64 = sim.state.masses.iter().sum();
    for _ in 0..steps {
        sim.step(dt).unwrap();
        let (k, u) = sim.energy();
        worst = worst.max((k + u - k0 - u0).abs() / k0);
        let centre: Point<2> = sim
            .state
            .positions
            .iter()
            .zip(&sim.state.masses)
            .map(|(x, m)| x * *m)
            .sum::<Point<2>>()
            / total;
        com = com.max((centre - Point::<2>::new(0.5, 0.5)).norm());
        assert!(
            sim.state.positions.iter().all(|x| WallBox::<2>::unit().contains(x)),
            "a particle left the box at t = {}",
            sim.time
        );
    }
    (sim, worst, com)
}

#[test]
fn a_point_symmetric_random_state_keeps_its_centre_of_mass_and_its_energy_between_walls() {
    // Random velocities of Mach up to 0.6 in a closed box with artificial viscosity, to t = 0.4:
    // momentum is not conserved (the walls push), but the state stays point-symmetric, so the
    // centre of mass stays at the centre to round-off; no particle leaves the box (those that
    // cross a wall are reflected back); and the energy error is second order in Δt (heat at
    // the kicks' centred velocities).
    let (sim, coarse, com) = symmetric_run(4e-3, 100, 1.0);
    let (fine_sim, fine, com_fine) = symmetric_run(2e-3, 200, 1.0);
    // Mirror ghosts are a soft wall: at this Mach number some particles cross it in a drift
    // and are reflected back (which changes neither the volumes nor the energy).
    eprintln!(
        "reflections {} and {}",
        sim.reflections, fine_sim.reflections
    );
    assert!(sim.reflections > 0);
    let ratio = coarse / fine;
    eprintln!("walls, α = 1: energy error {coarse:.3e} → {fine:.3e}, ratio {ratio:.2}");
    assert!(
        (3.0..5.0).contains(&ratio),
        "{coarse:e} / {fine:e} = {ratio}"
    );
    assert!(coarse < 1e-2, "{coarse}");
    assert!(
        com < 1e-13 && com_fine < 1e-13,
        "centre of mass moved by {com:e}"
    );
    // The walls did push: the momentum left its initial zero well beyond round-off at some
    // point, and the gas was heated.
    let (k, _) = sim.energy();
    let (_, v) = point_symmetric(16, 0.5, 3);
    let k0: f64 = v
        .iter()
        .zip(&sim.state.masses)
        .map(|(v, m)| 0.5 * m * v.norm_squared())
        .sum();
    assert!(k < 0.9 * k0, "{k} vs {k0}");
}

#[test]
fn bad_wall_settings_name_their_key() {
    let key = |setup: HydroSetup| match setup.validate() {
        Err(Error::InvalidSetting { key, .. }) => key,
        other => panic!("{other:?}"),
    };
    let sod = HydroSetup {
        boundary: Boundary::Walls,
        flow: Flow::Sod,
        equation_of_state: EquationOfStateKind::IdealGas,
        reynolds: None,
        artificial_viscosity: 1.0,
        end_time: Some(0.2),
        ..HydroSetup::taylor_green(2, 400, 10.0, 1.0)
    };
    assert!(sod.validate().is_ok());
    // Past the time the shock reaches the wall x = 1 (0.2854).
    assert_eq!(
        key(HydroSetup {
            end_time: Some(0.3),
            ..sod.clone()
        }),
        "end_time"
    );
    // h must stay below half the box: 10 spacings of a 20-wide lattice.
    assert_eq!(
        key(HydroSetup {
            smoothing_ratio: 10.0,
            ..sod.clone()
        }),
        "smoothing_ratio"
    );
    assert!(matches!(
        WallSphVolumes::<2>::new(0.5, Kernel::WendlandC2, WallBox::unit()),
        Err(Error::OutOfRange { .. })
    ));
    // The sparse path has no ghost velocities for viscous forces; a particle outside the box
    // is refused by both paths and by the volumes.
    let (mut x, v) = jittered(8, 1.0, 2);
    let model = walled(0.3, 1.0);
    let m = model.volumes.volumes(&x).unwrap();
    let e = vec![1.0; x.len()];
    let thermo = Thermo::Energies(&e);
    assert!(matches!(
        model.evaluate_thermo(&x, &v, &m, thermo),
        Err(Error::InvalidSetting {
            key: "boundary",
            ..
        })
    ));
    x[3][0] = -0.01;
    assert!(matches!(
        model.evaluate_with_thermo(&mut None, &x, &v, &m, thermo),
        Err(Error::InvalidSetting {
            key: "boundary",
            ..
        })
    ));
    assert!(matches!(
        model.volumes.volumes(&x),
        Err(Error::InvalidSetting {
            key: "boundary",
            ..
        })
    ));
}

fn sod_walls(particles: usize) -> HydroSetup {
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/sod-walls.toml"),
    )
    .unwrap();
    let table: toml::Table = toml::from_str(&text).unwrap();
    let mut setup: HydroSetup = table["hydro"].clone().try_into().unwrap();
    setup.particles = particles;
    setup
}

#[test]
fn sod_between_walls_converges_and_is_the_mirror_image_of_the_periodic_double_tube() {
    // examples/sod-walls.toml. The periodic double tube of 2m × 2m particles is mirror-symmetric
    // about x = ¼ and ¾ (and its lattice about every half-row in y), so its half between them,
    // scaled by 2 in space and time, is the walled tube of m × m particles: the same
    // discrete problem, which the two runs reproduce to round-off (a check of the ghosts'
    // volumes, pressures, mirrored velocities and heat).
    let walls = run_hydro::<2>(&sod_walls(400), &Silent, |_| Ok(())).unwrap();
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/sod.toml"),
    )
    .unwrap();
    let table: toml::Table = toml::from_str(&text).unwrap();
    let mut periodic: HydroSetup = table["hydro"].clone().try_into().unwrap();
    periodic.particles = 1600;
    periodic.end_time = Some(0.1);
    let periodic = run_hydro::<2>(&periodic, &Silent, |_| Ok(())).unwrap();
    assert_eq!(walls.steps, periodic.steps);
    let (a, b) = (
        walls.density_l1_error.unwrap(),
        periodic.density_l1_error.unwrap(),
    );
    assert!((a - b).abs() < 1e-10 * b, "{a} vs {b}");
    assert!((walls.energy_error - periodic.energy_error).abs() < 1e-9 * periodic.energy_error);
    // The L¹ density error falls with resolution (measured 0.0372 at 50², 0.0217 at 100²;
    // the first equals the periodic 100² run at t = 0.1).
    let coarse = run_hydro::<2>(&sod_walls(2500), &Silent, |_| Ok(())).unwrap();
    let fine = run_hydro::<2>(&sod_walls(10_000), &Silent, |_| Ok(())).unwrap();
    let (c, f) = (
        coarse.density_l1_error.unwrap(),
        fine.density_l1_error.unwrap(),
    );
    assert!(f < 0.8 * c && f < 0.02, "L¹ density error {c} → {f}");
    for r in [&coarse, &fine] {
        assert!(r.energy_error < 2e-3, "{r:?}");
        assert!((r.end_time - 0.2).abs() < 1e-12);
    }
}

#[test]
fn random_velocities_at_a_low_mach_number_stay_in_the_box_without_reflections() {
    // examples/hydro-periodic-random.toml as an ideal gas between walls (Mach ≤ 0.14, viscosity
    // and artificial viscosity): the ghosts' pressure keeps every particle inside, no
    // reflection is needed, and the energy is conserved (the viscous heat goes into e).
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../examples/hydro-periodic-random.toml"),
    )
    .unwrap();
    let table: toml::Table = toml::from_str(&text).unwrap();
    let mut setup: HydroSetup = table["hydro"].clone().try_into().unwrap();
    setup.particles = 400;
    setup.steps = Some(500);
    setup.boundary = Boundary::Walls;
    setup.equation_of_state = EquationOfStateKind::IdealGas;
    setup.gamma = Some(1.4);
    setup.artificial_viscosity = 1.0;
    let mut inside = true;
    let report = run_hydro::<2>(&setup, &Silent, |frame| {
        inside &= frame.positions.iter().all(|x| WallBox::<2>::unit().contains(x));
        Ok(())
    })
    .unwrap();
    assert!(inside);
    assert_eq!(report.wall_reflections, 0, "{report:?}");
    // Measured 4.1e-3 of K(0) (a CFL step; viscosity takes 98 % of K(0) over the run).
    assert!(report.energy_error < 1e-2, "{report:?}");
    // The walls push: momentum is not conserved (it is for the periodic box, 1e-12).
    assert!(report.momentum_error > 1e-6, "{report:?}");
}

/// The largest density on the star plateau left of the contact of Sod's tube at t = 0.1
/// (x in [0.50, 0.5927], the contact at 0.5 + u* t) of `setup`'s run, and its report.
fn contact_peak(setup: &HydroSetup) -> (f64, meshless::hydro::HydroReport) {
    let mut peak = 0.0_f64;
    let report = run_hydro::<2>(setup, &Silent, |frame| {
        peak = frame
            .positions
            .iter()
            .zip(frame.densities)
            .filter(|(x, _)| (0.50..=0.5927).contains(&x[0]))
            .map(|(_, &rho)| rho)
            .fold(0.0, f64::max);
        Ok(())
    })
    .unwrap();
    (peak, report)
}

#[test]
fn artificial_conductivity_conserves_energy_and_lowers_the_contact_overshoot() {
    // (1) Its pair terms are antisymmetric: Σ_i m_i de_i/dt = 0 to round-off, with walls
    // (ghost pairs included) and without, and the hottest particle cools.
    let (x, v) = jittered(10, 0.5, 8);
    let mut model = walled(0.3, 1.0);
    model.artificial_conductivity = 1.0;
    let m = model.volumes.volumes(&x).unwrap();
    let mut rng = SplitMix64::new(9);
    let e: Vec<f64> = (0..x.len()).map(|_| 1.0 + rng.next_f64()).collect();
    let eval = model
        .evaluate_with_thermo(&mut None, &x, &v, &m, Thermo::Energies(&e))
        .unwrap();
    let total: f64 = eval.conduction.iter().sum();
    let scale: f64 = eval.conduction.iter().map(|c| c.abs()).sum();
    assert!(
        scale > 0.0 && total.abs() < 1e-14 * scale,
        "{total} of {scale}"
    );
    let hottest = (0..x.len()).max_by(|&a, &b| e[a].total_cmp(&e[b])).unwrap();
    assert!(eval.conduction[hottest] < 0.0);
    // The sparse path does not have it: refused by name.
    assert!(matches!(
        model.evaluate_thermo(&x, &v, &m, Thermo::Energies(&e)),
        Err(Error::InvalidSetting {
            key: "artificial_conductivity",
            ..
        })
    ));
    // (2) examples/sod.toml at 50² (α_u = 1) against α_u = 0: the density peak left of the
    // contact falls (measured at 100²: 0.470 → 0.453, exact 0.426), the energy is still
    // conserved.
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/sod.toml"),
    )
    .unwrap();
    let table: toml::Table = toml::from_str(&text).unwrap();
    let mut setup: HydroSetup = table["hydro"].clone().try_into().unwrap();
    setup.particles = 2500;
    assert_eq!(setup.artificial_conductivity, 1.0);
    let (with, report) = contact_peak(&setup);
    setup.artificial_conductivity = 0.0;
    let (without, plain) = contact_peak(&setup);
    eprintln!(
        "contact peak {without} → {with}; L¹ {:?} → {:?}",
        plain.density_l1_error, report.density_l1_error
    );
    assert!(with < without - 0.005, "{without} → {with}");
    assert!(report.energy_error < 2e-3, "{report:?}");
    assert!(report.momentum_error < 1e-12, "{report:?}");
    // A barotropic law has no energy to conduct: refused by name.
    let barotropic = HydroSetup {
        artificial_conductivity: 0.5,
        ..HydroSetup::taylor_green(2, 400, 100.0, 0.1)
    };
    assert!(matches!(
        barotropic.validate(),
        Err(Error::InvalidSetting {
            key: "artificial_conductivity",
            ..
        })
    ));
    let negative = HydroSetup {
        artificial_conductivity: -1.0,
        ..setup
    };
    assert!(matches!(
        negative.validate(),
        Err(Error::InvalidSetting {
            key: "artificial_conductivity",
            ..
        })
    ));
}
