//! `evaluations.jsonl`: one line per evaluation the search flew, appended and synced as it
//! finishes. It is the search's memo: a search run again in the same directory replays its
//! deterministic schedule from the start and takes every journalled evaluation from here
//! instead of flying it, so a killed search continues where it stopped and ends with the
//! same `search.json`. A torn last line (the process died while writing it) is cut off, as
//! the campaign journal's is; a corrupt line anywhere else is an error naming it.

use super::optimise::EvalKey;
use crate::directory::{cut_to, scan_lines};
use crate::record::RunRecord;
use crate::{io_err, CampaignError};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The journal's file name.
pub const EVALUATIONS: &str = "evaluations.jsonl";

/// One journalled evaluation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Line {
    pub key: EvalKey,
    /// The unit point (for a campaign draw, the draw's position in the box).
    pub u: Vec<f64>,
    pub badness: Option<f64>,
    /// The run: dispersed values, status, metrics.
    pub record: RunRecord,
}

/// The journalled evaluations by key, with their line numbers.
pub type Memo = HashMap<EvalKey, (usize, Line)>;

/// The open journal and what it held when opened.
pub struct EvalJournal {
    file: Mutex<File>,
    path: PathBuf,
}

impl EvalJournal {
    /// Open `dir/evaluations.jsonl` for appending, returning the lines already in it (a torn
    /// last line cut off). An evaluation recorded twice must be recorded the same way.
    /// Lines come back by key, with their line numbers.
    pub fn open(dir: &Path) -> Result<(Self, Memo), CampaignError> {
        let path = dir.join(EVALUATIONS);
        let scan = scan_lines::<Line>(&path)?;
        if scan.torn_line.is_some() {
            cut_to(&path, scan.good_len)?;
        }
        let mut memo = Memo::new();
        for (line_no, l) in scan.records {
            if let Some((_, prev)) = memo.get(&l.key) {
                if *prev != l {
                    return Err(CampaignError::Corrupt {
                        path: path.display().to_string(),
                        line: line_no,
                        message: format!("evaluation {:?} is recorded twice, differently", l.key),
                    });
                }
            }
            memo.entry(l.key).or_insert((line_no, l));
        }
        let file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .map_err(|e| io_err(&path, e))?;
        Ok((
            Self {
                file: Mutex::new(file),
                path,
            },
            memo,
        ))
    }

    /// Append one line (one write call) and sync it to stable storage.
    pub fn append(&self, line: &Line) -> Result<(), CampaignError> {
        let mut text = serde_json::to_string(line).map_err(|e| crate::encode_err(&self.path, e))?;
        text.push('\n');
        let mut f = self.file.lock().unwrap_or_else(|e| e.into_inner());
        f.write_all(text.as_bytes())
            .and_then(|()| f.sync_data())
            .map_err(|e| io_err(&self.path, e))
    }
}
