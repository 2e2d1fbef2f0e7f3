//! Finds PETSc and MPI with pkg-config, generates the bindings with bindgen against the
//! installed headers and compiles the MPI shim (`csrc/shim.c`).
//!
//! The pkg-config names are `petsc` and `mpi` unless `MESHLESS_PETSC_PKG` / `MESHLESS_MPI_PKG`
//! say otherwise (e.g. `petsc64` for Debian's 64-bit-index build). Without PETSc the crate
//! builds with `cfg(meshless_no_petsc)`, where every entry point returns
//! `Error::NotInstalled`, so the workspace's test command still runs on a machine without
//! PETSc; `MESHLESS_REQUIRE_PETSC=1` (set by CI) makes a missing PETSc a build error instead.

use std::env;
use std::path::PathBuf;

fn main() {
    println!("cargo:rustc-check-cfg=cfg(meshless_no_petsc)");
    for var in [
        "MESHLESS_PETSC_PKG",
        "MESHLESS_MPI_PKG",
        "MESHLESS_REQUIRE_PETSC",
    ] {
        println!("cargo:rerun-if-env-changed={var}");
    }
    println!("cargo:rerun-if-changed=csrc");
    let petsc_name = env::var("MESHLESS_PETSC_PKG").unwrap_or_else(|_| "petsc".into());
    let mpi_name = env::var("MESHLESS_MPI_PKG").unwrap_or_else(|_| "mpi".into());
    let required = env::var("MESHLESS_REQUIRE_PETSC").is_ok_and(|v| v == "1");
    let found = pkg_config::Config::new()
        .probe(&petsc_name)
        .and_then(|petsc| Ok((petsc, pkg_config::Config::new().probe(&mpi_name)?)));
    let (petsc, mpi) = match found {
        Ok(libraries) => libraries,
        Err(e) if !required => {
            println!(
                "cargo:warning=PETSc/MPI not found by pkg-config ({e}); meshless-petsc is built \
                 without them and every entry point returns Error::NotInstalled"
            );
            println!("cargo:rustc-cfg=meshless_no_petsc");
            return;
        }
        Err(e) => panic!(
            "MESHLESS_REQUIRE_PETSC=1 but pkg-config cannot find `{petsc_name}` and `{mpi_name}`: {e}"
        ),
    };
    let includes: Vec<PathBuf> = petsc
        .include_paths
        .iter()
        .chain(&mpi.include_paths)
        .cloned()
        .collect();
    let mut shim = cc::Build::new();
    shim.file("csrc/shim.c").warnings(true);
    for dir in &includes {
        shim.include(dir);
    }
    shim.compile("meshless_mpi_shim");

    let mut builder = bindgen::Builder::default()
        .header("csrc/wrapper.h")
        .allowlist_function("(Petsc|Mat|Vec|KSP|PC|ISLocalToGlobal)[A-Za-z]*")
        .allowlist_function("meshless_.*")
        .allowlist_function("MPI_Comm_(rank|size)")
        .allowlist_var("PETSC_.*")
        .allowlist_type("(Petsc|Mat|Vec|KSP|PC|Insert|Norm)[A-Za-z]*")
        .default_enum_style(bindgen::EnumVariation::Consts)
        .layout_tests(false)
        .generate_comments(false)
        .parse_callbacks(Box::new(bindgen::CargoCallbacks::new()));
    for dir in &includes {
        builder = builder.clang_arg(format!("-I{}", dir.display()));
    }
    let bindings = builder.generate().expect("bindgen on the PETSc headers");
    let out = PathBuf::from(env::var("OUT_DIR").unwrap()).join("petsc_bindings.rs");
    bindings.write_to_file(out).expect("writing the PETSc bindings");
}
