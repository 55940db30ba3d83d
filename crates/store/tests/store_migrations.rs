//! Opening and migrations: the set is valid, a fresh file reaches the latest version, and a lab
//! at every earlier version migrates forward (with a backup written first and its data kept),
//! but only through `Store::open` (`db init`); the existing-only and read-only opens refuse an
//! older lab, an empty file and another application's SQLite file without changing them. The
//! loop over versions covers each new migration as it is added.

mod common;
use common::*;
use rusqlite::Connection;
use tintlab_store::*;

fn latest() -> usize {
    tintlab_store::open::latest_version()
}

#[test]
fn migrations_validate() {
    MIGRATIONS.validate().unwrap();
    assert!(latest() >= 1);
}

#[test]
fn from_empty_file() {
    let dir = tempfile::tempdir().unwrap();
    let s = Store::open(db_path(&dir)).unwrap();
    assert_eq!(s.schema_version().unwrap(), latest());
    assert!(s.open_report().created);
    assert_eq!(
        s.open_report().backup,
        None,
        "nothing to back up in a new file"
    );
    let mode: String = s
        .connection()
        .query_row("PRAGMA journal_mode", [], |r| r.get(0))
        .unwrap();
    assert_eq!(mode, "wal");
    let fk: i64 = s
        .connection()
        .query_row("PRAGMA foreign_keys", [], |r| r.get(0))
        .unwrap();
    assert_eq!(fk, 1);
    let sync: i64 = s
        .connection()
        .query_row("PRAGMA synchronous", [], |r| r.get(0))
        .unwrap();
    assert_eq!(sync, 2, "synchronous=FULL");
    assert_check_ok(&s);
    drop(s);
    // Reopening an up-to-date file migrates nothing and writes no backup.
    let s = Store::open(db_path(&dir)).unwrap();
    assert_eq!(s.open_report().from_version, latest());
    assert_eq!(s.open_report().backup, None);
}

#[test]
fn an_sqlite_file_that_is_no_lab_is_refused_untouched() {
    // A file that exists but was never a lab (another application's, or made by `sqlite3`).
    let dir = tempfile::tempdir().unwrap();
    let path = db_path(&dir);
    Connection::open(&path)
        .unwrap()
        .execute_batch("CREATE TABLE lab_notes (t TEXT); INSERT INTO lab_notes VALUES ('keep me');")
        .unwrap();
    let before = std::fs::read(&path).unwrap();
    for mode in [
        OpenMode::CreateOrUpgrade,
        OpenMode::Existing,
        OpenMode::ReadOnly,
    ] {
        let e = Store::open_with(&path, mode).err().unwrap();
        assert!(
            e.to_string()
                .contains("is not a tintlab lab (it is an SQLite database of another application"),
            "{mode:?}: {e}"
        );
    }
    assert_eq!(std::fs::read(&path).unwrap(), before);
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .flatten()
        .map(|e| e.file_name())
        .collect();
    assert_eq!(
        names.len(),
        1,
        "no backup, journal or lab made beside it: {names:?}"
    );
}

#[test]
fn an_empty_file_is_no_lab_for_reading_and_a_new_lab_for_db_init() {
    let dir = tempfile::tempdir().unwrap();
    let path = db_path(&dir);
    std::fs::write(&path, "").unwrap();
    for mode in [OpenMode::Existing, OpenMode::ReadOnly] {
        let e = Store::open_with(&path, mode).err().unwrap();
        assert!(e.to_string().contains("(it is an empty file)"), "{e}");
        assert_eq!(std::fs::metadata(&path).unwrap().len(), 0);
    }
    let s = Store::open(&path).unwrap();
    assert_eq!(s.schema_version().unwrap(), latest());
}

#[test]
fn only_db_init_upgrades_an_older_lab() {
    let dir = tempfile::tempdir().unwrap();
    let path = db_path(&dir);
    MIGRATIONS
        .to_version(&mut Connection::open(&path).unwrap(), 1)
        .unwrap();
    let before = std::fs::read(&path).unwrap();
    for mode in [OpenMode::Existing, OpenMode::ReadOnly] {
        let e = Store::open_with(&path, mode).err().unwrap();
        assert!(
            matches!(e, StoreError::Outdated { found: 1, .. }) && e.to_string().contains("db init"),
            "{e}"
        );
    }
    assert_eq!(std::fs::read(&path).unwrap(), before);
    let s = Store::open(&path).unwrap();
    assert_eq!(s.open_report().from_version, 1);
    // The backup was written whole (temporary file renamed), never left empty.
    let b = s.open_report().backup.clone().unwrap();
    assert!(std::fs::metadata(&b).unwrap().len() > 0);
    let tmp: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(tmp.is_empty(), "{tmp:?}");
}

#[test]
fn a_read_only_open_changes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let path = db_path(&dir);
    drop(Store::open(&path).unwrap());
    let before = std::fs::read(&path).unwrap();
    let s = Store::open_read_only(&path).unwrap();
    s.containers().unwrap();
    assert!(s.check().unwrap().ok());
    drop(s);
    assert_eq!(std::fs::read(&path).unwrap(), before);
}

#[test]
fn a_url_is_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let url = "postgresql://host/lab";
    let e = Store::open(url).err().unwrap();
    assert!(matches!(e, StoreError::UnsupportedLocation { .. }), "{e}");
    assert!(!std::path::Path::new("postgresql:").exists());
    drop(dir);
}

#[test]
fn from_every_earlier_version() {
    for v in 1..latest() {
        let dir = tempfile::tempdir().unwrap();
        let path = db_path(&dir);
        {
            let mut conn = Connection::open(&path).unwrap();
            MIGRATIONS.to_version(&mut conn, v).unwrap();
            conn.execute_batch(
                "CREATE TABLE lab_notes (t TEXT); INSERT INTO lab_notes VALUES ('keep me');",
            )
            .unwrap();
        }
        let mut s = Store::open(&path).unwrap();
        assert_eq!(s.open_report().from_version, v);
        assert_eq!(s.schema_version().unwrap(), latest());
        let backup = s
            .open_report()
            .backup
            .clone()
            .expect("a backup before migrating an existing file");
        let b = Connection::open(&backup).unwrap();
        let bv: i64 = b
            .query_row("PRAGMA user_version", [], |r| r.get(0))
            .unwrap();
        assert_eq!(
            bv as usize, v,
            "the backup is the file as it was before migrating"
        );
        let note: String = b
            .query_row("SELECT t FROM lab_notes", [], |r| r.get(0))
            .unwrap();
        assert_eq!(note, "keep me");
        // The migrated file works.
        seed(&mut s);
        assert_check_ok(&s);
    }
}

#[test]
fn refuses_a_newer_schema() {
    let dir = tempfile::tempdir().unwrap();
    let path = db_path(&dir);
    Store::open(&path).unwrap();
    Connection::open(&path)
        .unwrap()
        .pragma_update(None, "user_version", (latest() + 1) as i64)
        .unwrap();
    let e = Store::open(&path).err().unwrap();
    assert!(matches!(e, StoreError::NewerSchema { .. }), "{e}");
}

/// An idle lab's backup: the copy opens with the same containers and passes the check, and an
/// existing file is never overwritten. A backup taken while another process writes is
/// `tests/cli_db.rs`'s `backup_taken_while_another_process_writes_opens_and_passes_check`.
#[test]
fn backup_of_an_idle_lab_is_a_consistent_copy_and_never_overwrites() {
    let lab = lab();
    let dest = lab.dir.path().join("copy.sqlite");
    lab.store.backup(&dest).unwrap();
    let copy = Store::open(&dest).unwrap();
    assert_eq!(copy.containers().unwrap(), lab.store.containers().unwrap());
    assert_check_ok(&copy);
    assert!(
        lab.store.backup(&dest).is_err(),
        "never overwrite an existing file"
    );
}
