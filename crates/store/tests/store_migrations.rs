//! Migrations: the set is valid, a fresh file reaches the latest version, and a file at every
//! earlier version migrates forward (with a backup written first and its data kept). The loop
//! over versions covers each new migration as it is added.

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
fn from_every_earlier_version() {
    for v in 0..latest() {
        let dir = tempfile::tempdir().unwrap();
        let path = db_path(&dir);
        {
            let mut conn = Connection::open(&path).unwrap();
            if v == 0 {
                // A file that exists but was never migrated (e.g. made by `sqlite3`).
                conn.execute_batch(
                    "CREATE TABLE lab_notes (t TEXT); INSERT INTO lab_notes VALUES ('keep me');",
                )
                .unwrap();
            } else {
                MIGRATIONS.to_version(&mut conn, v).unwrap();
                conn.execute_batch(
                    "CREATE TABLE lab_notes (t TEXT); INSERT INTO lab_notes VALUES ('keep me');",
                )
                .unwrap();
            }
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
