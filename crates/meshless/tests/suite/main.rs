//! The library's integration tests, one module per topic, in one test binary: every binary
//! re-instantiates the library's dimension-generic code, so one binary compiles once what
//! fifteen binaries compiled fifteen times. Run one topic with `cargo test --release -p meshless
//! --test suite <module>::`.

mod ale;
mod consistent;
mod consistent_elasticity;
mod correction;
mod domains;
mod elasticity;
mod fracture;
mod fuzz_corpus;
mod fuzz_harness;
mod hydro;
mod hydro_walls;
mod mesh;
mod operators;
mod piece;
mod pipeline;
mod poisson;
mod poisson_3d;
mod poisson_common;
mod robustness;
mod solvers;
mod stokes_sweep;
mod trace;
mod trace_domains;
mod trace_elasticity;
mod volume;
mod volume_sfem;
mod weak_form;
