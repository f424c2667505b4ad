//! Helpers shared by the reader's integration tests.
#![allow(dead_code)]

use bumper_dynamics::{Model, RootJoint};
use bumper_io::{LogError, LogReader, ReadOptions, Sample};
use std::path::{Path, PathBuf};

/// The repository's root.
pub fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().and_then(Path::parent).expect("root")
}

/// The bundled anymal-kinova with its floating base.
pub fn anymal() -> Model {
    Model::from_urdf_file(root().join("robots/anymal_kinova/anymal-kinova.urdf"), RootJoint::Floating).expect("anymal")
}

/// `bytes` written to `name` in the integration tests' temporary directory (target/tmp: overwritten by the next run, removed by cargo clean).
pub fn tmp(name: &str, bytes: &[u8]) -> PathBuf {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("bumper-io-test");
    std::fs::create_dir_all(&dir).expect("dir");
    let p = dir.join(name);
    std::fs::write(&p, bytes).expect("write");
    p
}

/// Every sample of the log at `path`.
pub fn read_all(path: &Path, model: &Model, opts: ReadOptions) -> Result<Vec<Sample>, LogError> {
    let mut r = LogReader::open(path, model, opts)?;
    let mut s = r.new_sample(model);
    let mut out = Vec::new();
    while r.next_into(&mut s)? {
        out.push(s.clone());
    }
    Ok(out)
}
