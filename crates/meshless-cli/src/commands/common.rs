//! Arguments shared by the commands: domains by name or file, cloud generation, dimension
//! dispatch.

pub use meshless::cloud::default_boundary_nodes;

use anyhow::{bail, Context, Result};
use clap::Args;
use meshless::cloud::{CloudKind, Placement, PointCloud};
use meshless::geometry::{Crack, Domain};
use meshless::pde::setup::DomainSetup;
use meshless::progress::ProgressSink;
use meshless::volume::placement::{blue_noise, BlueNoiseParams, PlacementInfo};
use meshless::Point;
use std::path::{Path, PathBuf};

/// A domain named on the command line.
#[derive(Debug, Clone, PartialEq)]
pub enum DomainSpec {
    UnitSquare,
    UnitCube,
    /// Centre (0.5, 0.5), radius 0.4.
    Disk,
    /// Centre (0.5, 0.5, 0.5), radius 0.4.
    Ball,
    /// `box:x0,y0,x1,y1` or `box:x0,y0,z0,x1,y1,z1`.
    Box(Vec<f64>),
    /// A file: the `[domain]` table of a TOML file (a case file or a file holding only that
    /// table: polygons, holes, cracks, balls with holes, gmsh boundaries), or a 2-D gmsh
    /// `.msh` file whose boundary bounds the domain.
    File(DomainSetup),
}

impl DomainSpec {
    /// Parses `unit-square`, `unit-cube`, `disk`, `ball`, `box:…`, `FILE.toml` or `FILE.msh`.
    pub fn parse(text: &str) -> Result<Self> {
        if text.ends_with(".toml") {
            return Self::from_toml(Path::new(text));
        }
        if text.ends_with(".msh") {
            return Ok(DomainSpec::File(DomainSetup {
                gmsh: Some(text.into()),
                ..DomainSetup::default()
            }));
        }
        Ok(match text {
            "unit-square" => DomainSpec::UnitSquare,
            "unit-cube" => DomainSpec::UnitCube,
            "disk" => DomainSpec::Disk,
            "ball" => DomainSpec::Ball,
            _ => match text.strip_prefix("box:") {
                Some(list) => {
                    let numbers: Vec<f64> = list
                        .split(',')
                        .map(|s| s.trim().parse::<f64>())
                        .collect::<Result<_, _>>()
                        .with_context(|| format!("box corners must be numbers: {text:?}"))?;
                    if numbers.len() != 4 && numbers.len() != 6 {
                        bail!(
                            "a box is box:x0,y0,x1,y1 or box:x0,y0,z0,x1,y1,z1, got {} numbers",
                            numbers.len()
                        );
                    }
                    DomainSpec::Box(numbers)
                }
                None => bail!(
                    "unknown domain {text:?}: expected unit-square, unit-cube, disk, ball, \
                     box:x0,y0,x1,y1, a FILE.toml with a [domain] table or a 2-D gmsh FILE.msh"
                ),
            },
        })
    }

    /// The `[domain]` table of the TOML file `path`, checked; a relative `gmsh` path in it is
    /// relative to the file.
    fn from_toml(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read the domain file {}", path.display()))?;
        let mut table: toml::Table = toml::from_str(&text)
            .with_context(|| format!("{} is not valid TOML", path.display()))?;
        let Some(domain) = table.remove("domain") else {
            bail!("{} has no [domain] table", path.display());
        };
        let mut setup: DomainSetup = domain
            .try_into()
            .with_context(|| format!("{}: the [domain] table", path.display()))?;
        if let Some(file) = setup.gmsh.as_mut().filter(|file| file.is_relative()) {
            *file = path.parent().unwrap_or(Path::new("")).join(&*file);
        }
        let checked = match setup.checked_dimension() {
            Ok(2) => setup.domain::<2>().map(drop),
            Ok(_) => setup.domain::<3>().map(drop),
            Err(e) => Err(e),
        };
        checked.with_context(|| format!("the domain of {}", path.display()))?;
        Ok(DomainSpec::File(setup))
    }

    /// The dimension of the domain.
    pub fn dimension(&self) -> usize {
        match self {
            DomainSpec::UnitSquare | DomainSpec::Disk => 2,
            DomainSpec::UnitCube | DomainSpec::Ball => 3,
            DomainSpec::Box(numbers) => numbers.len() / 2,
            DomainSpec::File(setup) => setup.dimension(),
        }
    }

    /// The domain in `D` dimensions.
    pub fn domain<const D: usize>(&self) -> Result<Domain<D>> {
        if self.dimension() != D {
            bail!(
                "the domain is {}-dimensional, not {D}-dimensional",
                self.dimension()
            );
        }
        Ok(match self {
            DomainSpec::UnitSquare | DomainSpec::UnitCube => Domain::unit_box(),
            DomainSpec::Disk | DomainSpec::Ball => Domain::new_ball(Point::repeat(0.5), 0.4)?,
            DomainSpec::Box(numbers) => Domain::new_box(
                Point::from_fn(|a, _| numbers[a]),
                Point::from_fn(|a, _| numbers[D + a]),
            )?,
            DomainSpec::File(setup) => setup.domain::<D>()?,
        })
    }

    /// The cracks of the domain (only a file's `[domain]` table has any).
    pub fn cracks<const D: usize>(&self) -> Result<Vec<Crack>> {
        Ok(match self {
            DomainSpec::File(setup) => setup.cracks::<D>()?,
            _ => Vec::new(),
        })
    }
}

/// A clap value parser for a library enum by its serde name, so that the names (and the list of
/// accepted ones in the error) are declared once, in the library.
pub fn by_name<T: serde::de::DeserializeOwned>(text: &str) -> Result<T, String> {
    use serde::de::value::{Error, StrDeserializer};
    T::deserialize(StrDeserializer::<Error>::new(text)).map_err(|e| e.to_string())
}

/// A clap value parser for a finite number `> 0` (clap names the option in its error).
pub fn positive(text: &str) -> Result<f64, String> {
    in_range(text, "(0, ∞)", |x| x > 0.0)
}

/// A clap value parser for a jitter amplitude in `[0, 1]` half-spacings.
pub fn unit_interval(text: &str) -> Result<f64, String> {
    in_range(text, "[0, 1]", |x| (0.0..=1.0).contains(&x))
}

/// A clap value parser for a triangle angle bound in `[0, 30]` degrees.
pub fn angle_bound(text: &str) -> Result<f64, String> {
    in_range(text, "[0, 30] degrees", |x| (0.0..=30.0).contains(&x))
}

/// A clap value parser for a count `≥ 1`.
pub fn count(text: &str) -> Result<usize, String> {
    match text.parse::<usize>() {
        Ok(0) => Err("must be at least 1".into()),
        Ok(n) => Ok(n),
        Err(e) => Err(format!("{e} (expected a whole number ≥ 1)")),
    }
}

/// A finite number satisfying `accept`, or an error stating the accepted range.
fn in_range(text: &str, range: &str, accept: impl Fn(f64) -> bool) -> Result<f64, String> {
    let value: f64 = text
        .parse()
        .map_err(|e| format!("{e} (expected a number in {range})"))?;
    if value.is_finite() && accept(value) {
        Ok(value)
    } else {
        Err(format!("must be a finite number in {range}"))
    }
}

/// How to obtain the nodes: generated in a domain, or read from a CSV file.
#[derive(Debug, Clone, Args)]
pub struct CloudArgs {
    /// unit-square, unit-cube, disk, ball, box:x0,y0,x1,y1, a FILE.toml with a case file's
    /// [domain] table (polygons, holes, cracks, ball_holes, gmsh) or a 2-D gmsh FILE.msh whose
    /// boundary bounds the domain (default: the unit box of --dim).
    #[arg(long)]
    pub domain: Option<String>,
    /// Node placement: cartesian, halton, hammersley, random, jittered or blue-noise (Halton
    /// nodes moved by volume maximisation inside motionless layers, thesis §3.6).
    #[arg(long, value_parser = by_name::<Placement>, default_value = "halton")]
    pub kind: Placement,
    /// Number of interior nodes.
    #[arg(long, default_value_t = 2500, value_parser = count)]
    pub n: usize,
    /// Seed of random and jittered clouds; Halton skips this many points.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Jitter amplitude in half-spacings (jittered clouds).
    #[arg(long, default_value_t = 0.5, value_parser = unit_interval)]
    pub jitter: f64,
    /// Motionless confinement layers around the domain (blue noise).
    #[arg(long, default_value_t = 2)]
    pub layers: usize,
    /// Space dimension (2 or 3); inferred from the domain or the cloud file when omitted.
    #[arg(long)]
    pub dim: Option<usize>,
    /// Read the nodes from a CSV file (header x,y[,z]) instead of generating them.
    #[arg(long, conflicts_with_all = ["kind", "n", "seed", "jitter", "layers"])]
    pub cloud: Option<PathBuf>,
    /// No progress bar (blue-noise placement steps).
    #[arg(long)]
    pub quiet: bool,
}

impl CloudArgs {
    /// The domain given (or implied by `dim`), and the dimension to run in.
    pub fn resolve(&self) -> Result<(DomainSpec, usize)> {
        let file_dimension = match &self.cloud {
            Some(path) => Some(meshless::io::csv::dimension(path)?),
            None => None,
        };
        let implied = self.dim.or(file_dimension);
        let spec = match (&self.domain, implied) {
            (Some(name), _) => DomainSpec::parse(name)?,
            (None, Some(3)) => DomainSpec::UnitCube,
            (None, _) => DomainSpec::UnitSquare,
        };
        let dimension = spec.dimension();
        for (what, d) in [("--dim", self.dim), ("the cloud file", file_dimension)] {
            if let Some(d) = d {
                if d != dimension {
                    bail!("{what} says {d} dimensions but the domain is {dimension}-dimensional");
                }
            }
        }
        if !(2..=3).contains(&dimension) {
            bail!("only 2-D and 3-D runs are supported, not {dimension}-D");
        }
        Ok((spec, dimension))
    }

    /// The kind of generated cloud (blue noise starts from Halton).
    pub fn kind(&self) -> CloudKind {
        self.kind.kind(self.seed, self.jitter)
    }

    /// The interior nodes, `n` of them generated (or read from the file). Blue-noise nodes
    /// are optimised down to the Stokes error `placement_target`; the placement report comes
    /// with them.
    pub fn interior<const D: usize>(
        &self,
        domain: &Domain<D>,
        n: usize,
        placement_target: f64,
        progress: &dyn ProgressSink,
    ) -> Result<(PointCloud<D>, Option<PlacementInfo>)> {
        let (cloud, placement) = match (&self.cloud, self.kind) {
            (Some(path), _) => (meshless::io::csv::read(path)?, None),
            (None, Placement::BlueNoise) => {
                let mut params = BlueNoiseParams::default();
                params.halton_skip = self.seed;
                params.layers = self.layers;
                params.placement.stokes_target = placement_target;
                let blue = blue_noise(domain, n, &params, progress)?.converged(placement_target)?;
                (blue.interior, Some(blue.info))
            }
            (None, _) => (PointCloud::generate(domain, self.kind(), n)?, None),
        };
        cloud.validate()?;
        Ok((cloud, placement))
    }
}

/// Creates the output directory `dir` and checks that it is writable before a long run, so
/// that a bad `--out` fails at once rather than after the run.
pub fn prepare_out_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    meshless::io::atomic::check_writable_dir(dir)?;
    Ok(())
}

/// `report` as pretty JSON, also written (atomically) to `out/name` when there is an `out`.
pub fn json_report(
    report: &impl serde::Serialize,
    out: Option<&Path>,
    name: &str,
) -> Result<String> {
    let json = serde_json::to_string_pretty(report)?;
    if let Some(dir) = out {
        meshless::io::atomic::write_atomically(&dir.join(name), |w| w.write_all(json.as_bytes()))?;
    }
    Ok(json)
}
