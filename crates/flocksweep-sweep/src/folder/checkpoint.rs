//! The checkpoint parts of an output folder: their names, writing, reading, and what happens
//! to a part that cannot be trusted.
//!
//! A part is a Parquet file of `runs.parquet` rows in `<out>/parts/`, named
//! `part-<shard tag>-<seq>-<hash>.parquet`, where the hash is the first 16 hex digits of the
//! SHA-256 of the file's bytes. Parts are written whole to a temporary file and renamed into
//! place, so a crash leaves no half part under a part's name; the hash catches what a disk
//! damages later. A part that fails either check is renamed to `*.corrupt` and its jobs count
//! as not done, so the next run computes them again.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

use crate::exec::events::RunnerEvent;
use crate::folder::PARTS_DIR;
use crate::folder::record::JobRecord;
use crate::folder::store::{
    StoreError, atomic_write, parquet_bytes, read_parquet_bytes, records_from_batch, runs_batch,
    runs_schema,
};
use crate::spec::job::JobKey;
use crate::spec::shard::Shard;
use crate::spec::{Sweep, hex};

/// Finished jobs by key, and whether each succeeded.
pub type Completed = HashMap<JobKey, bool>;

/// The checkpoint folder of an output folder.
pub fn parts_dir(dir: &Path) -> PathBuf {
    dir.join(PARTS_DIR)
}

/// The checkpoint parts of `dir`, sorted by name. Temporary files (hidden) are not parts.
pub fn part_files(dir: &Path) -> Result<Vec<PathBuf>, StoreError> {
    let parts = parts_dir(dir);
    if !parts.exists() {
        return Ok(Vec::new());
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(&parts)
        .map_err(|source| StoreError::Io {
            path: parts.clone(),
            error: source,
        })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("part-") && n.ends_with(".parquet"))
        })
        .collect();
    files.sort();
    Ok(files)
}

/// The file name of checkpoint `seq` of shard `tag` with these bytes:
/// `part-<tag>-<seq>-<first 16 hex digits of SHA-256(bytes)>.parquet`.
pub fn part_name(tag: &str, seq: u64, bytes: &[u8]) -> String {
    let digest = Sha256::digest(bytes);
    format!("part-{tag}-{seq:06}-{}.parquet", &hex(&digest)[..16])
}

/// Reads a checkpoint whole and checks it against the hash in its name.
pub fn read_part(path: &Path) -> Result<Vec<JobRecord>, StoreError> {
    let bytes = read_checked(path)?;
    let (batches, meta) = read_parquet_bytes(bytes, path)?;
    check_engine(path, &meta)?;
    let mut all = Vec::new();
    for b in &batches {
        all.extend(records_from_batch(b, path)?);
    }
    Ok(all)
}

/// A checkpoint's bytes, checked against the hash in its name ([`part_name`]).
pub fn read_checked(path: &Path) -> Result<Vec<u8>, StoreError> {
    let bytes = std::fs::read(path).map_err(|source| StoreError::Io {
        path: path.to_path_buf(),
        error: source,
    })?;
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
    let want = name
        .strip_suffix(".parquet")
        .and_then(|n| n.rsplit('-').next())
        .unwrap_or("");
    let got = &hex(&Sha256::digest(&bytes))[..16];
    if want != got {
        return Err(StoreError::Format {
            path: path.to_path_buf(),
            message: format!(
                "content hash {got} does not match the name's {want}: the file is damaged"
            ),
        });
    }
    Ok(bytes)
}

/// The refusal of a part none of whose `rows` jobs is a job of the sweep with `spec_hash`.
pub fn not_of_this_sweep(path: &Path, rows: usize, spec_hash: &str) -> StoreError {
    StoreError::ForeignPart {
        path: path.to_path_buf(),
        message: format!(
            "none of its {rows} jobs is a job of this folder's spec (spec hash {spec_hash}): a \
             part of another sweep? move it out of parts/"
        ),
    }
}

/// The metadata key of the engine version ([`flocksweep_model::ENGINE_VERSION`]) in parts and
/// final files.
pub const ENGINE_KEY: &str = "flocksweep.engine";

/// Refuses a part written by another engine (one without the key is engine 1): its results
/// would not be the bits this engine computes, so mixing them would make a folder whose rows
/// depend on when each job ran.
pub(crate) fn check_engine(path: &Path, meta: &[(String, String)]) -> Result<(), StoreError> {
    let found = meta
        .iter()
        .find(|(k, _)| k == ENGINE_KEY)
        .map_or("1", |(_, v)| v.as_str());
    let this = flocksweep_model::ENGINE_VERSION.to_string();
    if found == this {
        return Ok(());
    }
    Err(StoreError::ForeignPart {
        path: path.to_path_buf(),
        message: format!(
            "written by engine {found} of flocksweep, and this is engine {this} \
             ({ENGINE_CHANGES}): the same spec gives other bits, so the folder's results \
             cannot be mixed. Finish the folder with the flocksweep that started it, or run \
             the sweep into a new folder"
        ),
    })
}

/// What the last change of engine changed, for the refusal above.
const ENGINE_CHANGES: &str = "engine 2 sums the flocking pairs in a canonical, spatially \
     sorted agent order, to skip pairs that cannot interact";

/// Refuses the folder if one of its parts was written by another engine, reading only each
/// part's footer: the check that runs before anything in the folder is written. A part whose
/// footer cannot be read is left to [`for_each_part`] (moved aside as damaged).
pub fn check_engines(dir: &Path) -> Result<(), StoreError> {
    use parquet::file::reader::{FileReader, SerializedFileReader};
    for path in part_files(dir)? {
        let Ok(file) = std::fs::File::open(&path) else {
            continue;
        };
        let Ok(reader) = SerializedFileReader::new(file) else {
            continue;
        };
        check_engine(&path, &crate::folder::store::key_values(reader.metadata()))?;
    }
    Ok(())
}

/// Calls `each` with the path and records of every checkpoint of `dir`, one part at a time,
/// in name order; an error from `each` stops the loop. A part that cannot be read or whose
/// content does not match the hash in its name (a crash mid-write could leave one, though
/// parts are renamed into place only once complete; a disk could damage one) is renamed to
/// `*.corrupt`, reported, and skipped: its jobs count as not done.
pub fn for_each_part(
    dir: &Path,
    on_event: &(dyn Fn(RunnerEvent) + Sync),
    each: impl FnMut(&Path, Vec<JobRecord>) -> Result<(), StoreError>,
) -> Result<(), StoreError> {
    for_each_part_as(dir, Damaged::SetAside, on_event, each)
}

/// What reading the checkpoints does with a part that fails its checks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Damaged {
    /// Rename it to `*.corrupt` and report it (a run, a merge).
    SetAside,
    /// Skip it and leave the folder as it is (readers that must not write: `status`,
    /// `serve`); its jobs count as not done.
    Skip,
}

/// [`for_each_part`], with `damaged` saying what becomes of a damaged part.
pub fn for_each_part_as(
    dir: &Path,
    damaged: Damaged,
    on_event: &(dyn Fn(RunnerEvent) + Sync),
    mut each: impl FnMut(&Path, Vec<JobRecord>) -> Result<(), StoreError>,
) -> Result<(), StoreError> {
    for path in part_files(dir)? {
        match read_part(&path) {
            Ok(records) => each(&path, records)?,
            // A part of another engine is whole: refused, never moved aside.
            Err(e @ StoreError::ForeignPart { .. }) => return Err(e),
            Err(_) if damaged == Damaged::Skip => {}
            Err(e) => {
                let aside = path.with_extension("parquet.corrupt");
                std::fs::rename(&path, &aside).map_err(|source| StoreError::Io {
                    path: path.clone(),
                    error: source,
                })?;
                on_event(RunnerEvent::CorruptCheckpoint {
                    path: aside,
                    reason: e.to_string(),
                });
            }
        }
    }
    Ok(())
}

/// The finished jobs of `dir`: key and success only, so memory stays small however many.
pub fn load_completed(
    dir: &Path,
    on_event: &(dyn Fn(RunnerEvent) + Sync),
) -> Result<Completed, StoreError> {
    let mut done = Completed::new();
    for_each_part(dir, on_event, |_, records| {
        for r in records {
            done.entry(r.key).or_insert(r.is_ok());
        }
        Ok(())
    })?;
    Ok(done)
}

/// Testing aid: checkpoint writes that fail on purpose, as a full disk would, so that the
/// end-to-end tests can check that such a failure is reported and the folder resumes.
///
/// It is kept out of [`RunnerConfig`](crate::RunnerConfig) so that production code never
/// carries it: only `flocksweep sweep` reads it, from the environment (the name is part of the
/// e2e tests' contract), and passes it to [`execute_with_faults`](crate::execute_with_faults).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FaultInjection {
    /// Make every checkpoint write after this many fail with "no space left on device".
    pub fail_after_checkpoints: Option<u64>,
}

impl FaultInjection {
    /// The environment variable that [`FaultInjection::from_env`] reads.
    pub const ENV_VAR: &str = "FLOCKSWEEP_FAIL_AFTER_CHECKPOINTS";

    /// No injected failures.
    pub const NONE: FaultInjection = FaultInjection {
        fail_after_checkpoints: None,
    };

    /// The failures asked for by `FLOCKSWEEP_FAIL_AFTER_CHECKPOINTS=<count>`; none when it is
    /// unset or not a number.
    pub fn from_env() -> FaultInjection {
        FaultInjection {
            fail_after_checkpoints: std::env::var(Self::ENV_VAR)
                .ok()
                .and_then(|v| v.parse().ok()),
        }
    }
}

/// Buffers finished jobs and writes them as checkpoint parts of one shard.
pub(crate) struct PartWriter<'a> {
    sweep: &'a Sweep,
    dir: PathBuf,
    tag: String,
    seq: u64,
    pending: Vec<JobRecord>,
    written: u64,
    faults: FaultInjection,
    /// When this writer's run began (Unix seconds), written into every part as
    /// [`SESSION_KEY`] so that `status` can tell the time jobs ran from gaps between runs.
    session: String,
}

/// The metadata key of a part's run start (Unix seconds, three decimals).
pub const SESSION_KEY: &str = "flocksweep.session";

impl<'a> PartWriter<'a> {
    /// A writer into `dir/parts/` that numbers its parts after the shard's existing ones, so
    /// that a resumed run never replaces a part of an earlier one.
    pub(crate) fn new(
        sweep: &'a Sweep,
        dir: &Path,
        shard: &Shard,
        faults: FaultInjection,
    ) -> Result<PartWriter<'a>, StoreError> {
        let parts = parts_dir(dir);
        std::fs::create_dir_all(&parts).map_err(|source| StoreError::Io {
            path: parts.clone(),
            error: source,
        })?;
        let tag = shard.tag();
        let prefix = format!("part-{tag}-");
        let seq = std::fs::read_dir(&parts)
            .map_err(|source| StoreError::Io {
                path: parts.clone(),
                error: source,
            })?
            .filter_map(|e| e.ok()?.file_name().into_string().ok())
            .filter_map(|n| {
                // The number ends at the hash that follows it (or, in names without one, at
                // the extension).
                n.strip_prefix(&prefix)?
                    .split(['-', '.'])
                    .next()?
                    .parse::<u64>()
                    .ok()
            })
            .max()
            .map_or(0, |m| m + 1);
        Ok(PartWriter {
            sweep,
            dir: parts,
            tag,
            seq,
            pending: Vec::new(),
            written: 0,
            faults,
            session: format!(
                "{:.3}",
                std::time::SystemTime::now()
                    .duration_since(std::time::UNIX_EPOCH)
                    .map_or(0.0, |d| d.as_secs_f64())
            ),
        })
    }

    /// Adds a finished job to the next part.
    pub(crate) fn push(&mut self, record: JobRecord) {
        self.pending.push(record);
    }

    /// Jobs waiting for the next part.
    pub(crate) fn pending(&self) -> usize {
        self.pending.len()
    }

    /// Writes the waiting jobs as one part, in expansion order; returns how many.
    pub(crate) fn flush(&mut self) -> Result<usize, StoreError> {
        self.pending.sort_by_key(|r| (r.point, r.realization));
        let batch = runs_batch(self.sweep, &self.pending);
        let meta = vec![
            (
                "flocksweep.spec_hash".to_string(),
                self.sweep.spec_hash.clone(),
            ),
            (
                ENGINE_KEY.to_string(),
                flocksweep_model::ENGINE_VERSION.to_string(),
            ),
            (SESSION_KEY.to_string(), self.session.clone()),
        ];
        let provisional = self
            .dir
            .join(format!("part-{}-{:06}.parquet", self.tag, self.seq));
        let bytes = parquet_bytes(&provisional, runs_schema(), &[batch], &meta)?;
        // The name carries a hash of the content, so any damage to the file is detected.
        let path = self.dir.join(part_name(&self.tag, self.seq, &bytes));
        // Testing path: fail as a full disk would, before anything reaches the folder.
        if self
            .faults
            .fail_after_checkpoints
            .is_some_and(|limit| self.written >= limit)
        {
            return Err(StoreError::Io {
                path,
                error: std::io::Error::new(
                    std::io::ErrorKind::StorageFull,
                    format!(
                        "no space left on device (injected by {})",
                        FaultInjection::ENV_VAR
                    ),
                ),
            });
        }
        atomic_write(&path, |f| {
            use std::io::Write;
            f.write_all(&bytes).map_err(|source| StoreError::Io {
                path: path.clone(),
                error: source,
            })
        })?;
        self.seq += 1;
        self.written += 1;
        let rows = self.pending.len();
        self.pending.clear();
        Ok(rows)
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Mutex;

    use super::*;
    use crate::testutil::{record, tiny_sweep, write_part};

    /// The name of a part file, as text.
    fn name(path: &Path) -> &str {
        path.file_name().unwrap().to_str().unwrap()
    }

    #[test]
    fn a_part_of_another_engine_is_refused_and_left_in_place() {
        let sweep = tiny_sweep();
        let dir = tempfile::tempdir().unwrap();
        let parts = dir.path().join("parts");
        std::fs::create_dir_all(&parts).unwrap();
        // A part as the previous engine wrote it: no engine key.
        let batch = crate::folder::store::runs_batch(&sweep, &[record(&sweep, 0, true)]);
        let meta = vec![("flocksweep.spec_hash".to_string(), sweep.spec_hash.clone())];
        let tmp = parts.join("part-all-000000.parquet");
        let bytes = crate::folder::store::parquet_bytes(
            &tmp,
            crate::folder::store::runs_schema(),
            &[batch],
            &meta,
        )
        .unwrap();
        let old = parts.join(part_name("all", 0, &bytes));
        std::fs::write(&old, &bytes).unwrap();
        let err = load_completed(dir.path(), &|_| panic!("no event expected")).unwrap_err();
        let text = err.to_string();
        assert!(matches!(err, StoreError::ForeignPart { .. }), "{text}");
        assert!(text.contains(old.to_str().unwrap()), "{text}");
        assert!(
            text.contains("engine 1") && text.contains("this is engine 2"),
            "{text}"
        );
        assert!(old.exists(), "the part stays where it was");
        assert_eq!(part_files(dir.path()).unwrap(), vec![old]);
        // One of this engine next to it is read.
        std::fs::remove_file(part_files(dir.path()).unwrap().remove(0)).unwrap();
        write_part(
            &sweep,
            dir.path(),
            Shard::WHOLE,
            vec![record(&sweep, 1, true)],
        );
        assert_eq!(load_completed(dir.path(), &|_| {}).unwrap().len(), 1);
    }

    #[test]
    fn a_part_is_written_named_by_its_hash_and_read_back() {
        let sweep = tiny_sweep();
        let dir = tempfile::tempdir().unwrap();
        // Out of order on purpose: a part holds its rows in expansion order.
        let written = vec![
            record(&sweep, 4, true),
            record(&sweep, 1, false),
            record(&sweep, 0, true),
        ];
        write_part(&sweep, dir.path(), Shard::WHOLE, written.clone());
        write_part(
            &sweep,
            dir.path(),
            Shard::WHOLE,
            vec![record(&sweep, 5, true)],
        );

        let parts = part_files(dir.path()).unwrap();
        assert_eq!(parts.len(), 2);
        let bytes = std::fs::read(&parts[0]).unwrap();
        assert_eq!(name(&parts[0]), part_name("all", 0, &bytes));
        assert!(name(&parts[0]).starts_with("part-all-000000-"));
        assert!(name(&parts[1]).starts_with("part-all-000001-"));
        let hash = name(&parts[0])
            .strip_prefix("part-all-000000-")
            .and_then(|n| n.strip_suffix(".parquet"))
            .unwrap();
        assert_eq!(hash, &hex(&Sha256::digest(&bytes))[..16]);

        let mut expected = written;
        expected.sort_by_key(|r| (r.point, r.realization));
        assert_eq!(read_part(&parts[0]).unwrap(), expected);
        assert_eq!(read_part(&parts[1]).unwrap(), vec![record(&sweep, 5, true)]);

        let completed = load_completed(dir.path(), &|_| panic!("no event expected")).unwrap();
        let want: Completed = [(0, true), (1, false), (4, true), (5, true)]
            .into_iter()
            .map(|(i, ok)| (sweep.job(i).key, ok))
            .collect();
        assert_eq!(completed, want);
    }

    #[test]
    fn a_resumed_writer_numbers_after_the_existing_parts_of_its_shard() {
        let sweep = tiny_sweep();
        let dir = tempfile::tempdir().unwrap();
        let half = Shard { index: 2, count: 2 };
        for i in 0..3 {
            write_part(&sweep, dir.path(), half, vec![record(&sweep, i, true)]);
        }
        write_part(
            &sweep,
            dir.path(),
            Shard::WHOLE,
            vec![record(&sweep, 3, true)],
        );
        let files = part_files(dir.path()).unwrap();
        let prefixes = [
            "part-all-000000-",
            "part-s0002of0002-000000-",
            "part-s0002of0002-000001-",
            "part-s0002of0002-000002-",
        ];
        assert_eq!(files.len(), prefixes.len(), "{files:?}");
        for (file, prefix) in files.iter().zip(prefixes) {
            assert!(name(file).starts_with(prefix), "{file:?} is not {prefix}…");
        }
        assert_eq!(load_completed(dir.path(), &|_| {}).unwrap().len(), 4);
    }

    #[test]
    fn temporary_and_set_aside_files_are_not_parts() {
        let sweep = tiny_sweep();
        let dir = tempfile::tempdir().unwrap();
        write_part(
            &sweep,
            dir.path(),
            Shard::WHOLE,
            vec![record(&sweep, 0, true)],
        );
        let parts = parts_dir(dir.path());
        std::fs::write(parts.join(".part-all-000001-x.parquet.tmp-1"), b"half").unwrap();
        std::fs::write(parts.join("part-all-000002-0123.parquet.corrupt"), b"bad").unwrap();
        let files = part_files(dir.path()).unwrap();
        assert_eq!(files.len(), 1, "{files:?}");
        assert!(name(&files[0]).starts_with("part-all-000000-"));
        assert!(part_files(&dir.path().join("absent")).unwrap().is_empty());
    }

    #[test]
    fn a_part_whose_bytes_do_not_match_its_name_is_refused() {
        let sweep = tiny_sweep();
        let dir = tempfile::tempdir().unwrap();
        write_part(
            &sweep,
            dir.path(),
            Shard::WHOLE,
            vec![record(&sweep, 2, true)],
        );
        let path = part_files(dir.path()).unwrap().remove(0);
        let bytes = std::fs::read(&path).unwrap();

        // Intact bytes under another hash.
        let renamed = parts_dir(dir.path()).join("part-all-000000-0000000000000000.parquet");
        std::fs::rename(&path, &renamed).unwrap();
        let e = read_part(&renamed).unwrap_err().to_string();
        assert!(
            e.contains("does not match the name's 0000000000000000"),
            "{e}"
        );

        // One byte changed under the right name: still a readable Parquet file, perhaps, but
        // not the one that was written.
        let mut damaged = bytes.clone();
        let mid = damaged.len() / 2;
        damaged[mid] ^= 0x01;
        std::fs::remove_file(&renamed).unwrap();
        std::fs::write(&path, &damaged).unwrap();
        let e = read_part(&path).unwrap_err().to_string();
        assert!(e.contains("the file is damaged"), "{e}");

        std::fs::write(&path, &bytes).unwrap();
        assert_eq!(read_part(&path).unwrap(), vec![record(&sweep, 2, true)]);
    }

    #[test]
    fn a_damaged_part_is_set_aside_and_its_jobs_count_as_missing() {
        let sweep = tiny_sweep();
        let dir = tempfile::tempdir().unwrap();
        write_part(
            &sweep,
            dir.path(),
            Shard::WHOLE,
            vec![record(&sweep, 0, true), record(&sweep, 1, true)],
        );
        write_part(
            &sweep,
            dir.path(),
            Shard::WHOLE,
            vec![record(&sweep, 2, true), record(&sweep, 3, false)],
        );
        let parts = part_files(dir.path()).unwrap();
        // A crash mid-write, as the rename would never allow: the first half of the file.
        let bytes = std::fs::read(&parts[0]).unwrap();
        std::fs::write(&parts[0], &bytes[..bytes.len() / 2]).unwrap();

        let events = Mutex::new(Vec::new());
        let completed = load_completed(dir.path(), &|e| events.lock().unwrap().push(e)).unwrap();
        let want: Completed = [(2, true), (3, false)]
            .into_iter()
            .map(|(i, ok)| (sweep.job(i).key, ok))
            .collect();
        assert_eq!(completed, want, "jobs 0 and 1 are not done");

        let aside = parts[0].with_extension("parquet.corrupt");
        assert!(aside.exists() && !parts[0].exists());
        let events = events.into_inner().unwrap();
        assert_eq!(events.len(), 1, "{events:?}");
        match &events[0] {
            RunnerEvent::CorruptCheckpoint { path, reason } => {
                assert_eq!(path, &aside);
                assert!(reason.contains("does not match"), "{reason}");
            }
            other => panic!("unexpected {other:?}"),
        }
        // Set aside once: the next reading finds only the good part, and says nothing.
        assert_eq!(part_files(dir.path()).unwrap(), vec![parts[1].clone()]);
        let again = load_completed(dir.path(), &|e| panic!("{e:?}")).unwrap();
        assert_eq!(again, want);
    }

    #[test]
    fn the_first_record_of_a_job_decides_whether_it_succeeded() {
        let sweep = tiny_sweep();
        let dir = tempfile::tempdir().unwrap();
        write_part(
            &sweep,
            dir.path(),
            Shard::WHOLE,
            vec![record(&sweep, 0, false)],
        );
        write_part(
            &sweep,
            dir.path(),
            Shard::WHOLE,
            vec![record(&sweep, 0, true)],
        );
        let completed = load_completed(dir.path(), &|_| {}).unwrap();
        assert_eq!(completed.len(), 1);
        assert!(
            !completed[&sweep.job(0).key],
            "the later success does not count"
        );
    }

    #[test]
    fn injected_write_failures_start_after_the_given_count_and_leave_nothing_behind() {
        let sweep = tiny_sweep();
        let dir = tempfile::tempdir().unwrap();
        let faults = FaultInjection {
            fail_after_checkpoints: Some(1),
        };
        let mut writer = PartWriter::new(&sweep, dir.path(), &Shard::WHOLE, faults).unwrap();
        writer.push(record(&sweep, 0, true));
        writer.push(record(&sweep, 1, true));
        assert_eq!(writer.pending(), 2);
        assert_eq!(writer.flush().unwrap(), 2);
        assert_eq!(writer.pending(), 0);
        writer.push(record(&sweep, 2, true));
        let e = writer.flush().unwrap_err();
        match &e {
            StoreError::Io {
                path,
                error: source,
            } => {
                assert_eq!(source.kind(), std::io::ErrorKind::StorageFull);
                assert!(name(path).starts_with("part-all-000001-"), "{path:?}");
            }
            other => panic!("unexpected {other:?}"),
        }
        assert!(e.to_string().contains("no space left on device"), "{e}");
        let files: Vec<_> = std::fs::read_dir(parts_dir(dir.path()))
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(files.len(), 1, "only the first part: {files:?}");
        assert_eq!(load_completed(dir.path(), &|_| {}).unwrap().len(), 2);
        assert_eq!(FaultInjection::default(), FaultInjection::NONE);
    }
}
