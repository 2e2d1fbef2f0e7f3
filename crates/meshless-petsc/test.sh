#!/usr/bin/env bash
# The CLI's distributed tests (`meshless solve --petsc` under mpirun, issue 17). They need the
# CLI built with the `petsc` feature, so they run here rather than in `cargo test --workspace`
# (which runs meshless-petsc's own mpirun tests whenever PETSc is installed). Without PETSc
# they are skipped with a message, unless MESHLESS_REQUIRE_PETSC=1 (CI), where that fails.
set -euo pipefail
cd "$(dirname "$0")/../.."
if ! pkg-config --exists "${MESHLESS_PETSC_PKG:-petsc}" || ! command -v mpirun >/dev/null; then
  if [ "${MESHLESS_REQUIRE_PETSC:-0}" = 1 ]; then
    echo "meshless-petsc: PETSc or mpirun is missing but MESHLESS_REQUIRE_PETSC=1" >&2
    exit 1
  fi
  echo "meshless-petsc: PETSc or mpirun is not installed; distributed tests skipped (bash .ci/install-petsc)"
  exit 0
fi
cargo test --release -p meshless-cli --features petsc --test petsc
