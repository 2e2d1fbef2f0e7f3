//! Replays the fuzz regression corpus (`tests/fuzz_corpus/<target>/`) through the harnesses of
//! `fuzz/` on stable: every input that once crashed a reader, and a seed of valid files, must
//! parse or fail with an error, never panic.

use crate::fuzz_harness;

use std::path::Path;

#[test]
fn every_corpus_file_replays_without_panic() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz_corpus");
    for (name, harness) in fuzz_harness::TARGETS {
        let directory = root.join(name);
        let mut files: Vec<_> = std::fs::read_dir(&directory)
            .unwrap_or_else(|e| panic!("{}: {e}", directory.display()))
            .map(|entry| entry.unwrap().path())
            .collect();
        files.sort();
        assert!(!files.is_empty(), "{name}: empty corpus");
        for file in files {
            let data = std::fs::read(&file).unwrap();
            let outcome = std::panic::catch_unwind(|| harness(&data));
            assert!(outcome.is_ok(), "{name}: {} panics", file.display());
        }
    }
}
