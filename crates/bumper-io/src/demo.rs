//! The demo dataset embedded in the binary (crates/bumper-io/data/demo/README.md).

use crate::log::{LogError, LogReader, ReadOptions};
use bumper_dynamics::Model;
use flate2::read::MultiGzDecoder;

/// One embedded log: file name and gzip bytes.
#[derive(Clone, Copy, Debug)]
pub struct DemoLog {
    /// File name (as in data/demo/).
    pub name: &'static str,
    /// The gzip-compressed CSV.
    pub bytes: &'static [u8],
}

/// The embedded logs (for the bundled anymal-kinova).
pub const DEMO_LOGS: [DemoLog; 3] = [
    DemoLog { name: "stance_noload__r00.csv.gz", bytes: include_bytes!("../data/demo/stance_noload__r00.csv.gz") },
    DemoLog {
        name: "armmotion_noload__r00.csv.gz",
        bytes: include_bytes!("../data/demo/armmotion_noload__r00.csv.gz"),
    },
    DemoLog { name: "gripper_stance__r00.csv.gz", bytes: include_bytes!("../data/demo/gripper_stance__r00.csv.gz") },
];

impl DemoLog {
    /// A streaming reader of this log for `model`.
    pub fn reader(&self, model: &Model) -> Result<LogReader, LogError> {
        LogReader::from_reader(Box::new(MultiGzDecoder::new(self.bytes)), self.name, model, ReadOptions::default())
    }
}
