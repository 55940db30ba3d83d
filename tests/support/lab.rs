//! A lab database's rows as text, to show that a refused command left the lab unchanged.

use std::collections::BTreeMap;
use std::path::Path;

/// Every row of every table of the lab at `db`, table by table in rowid order (values in their
/// SQLite types, so a changed number or text shows).
pub fn dump(db: &Path) -> BTreeMap<String, Vec<String>> {
    let store = tintlab_store::Store::open(db).expect("open the lab");
    let conn = store.connection();
    let tables: Vec<String> = conn
        .prepare("SELECT name FROM sqlite_master WHERE type = 'table' ORDER BY name")
        .unwrap()
        .query_map([], |r| r.get::<_, String>(0))
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
    let mut out = BTreeMap::new();
    for t in tables {
        let mut st = conn
            .prepare(&format!("SELECT * FROM \"{t}\" ORDER BY rowid"))
            .or_else(|_| conn.prepare(&format!("SELECT * FROM \"{t}\"")))
            .unwrap();
        let n = st.column_count();
        let rows: Vec<String> = st
            .query_map([], |r| {
                Ok((0..n)
                    .map(|i| format!("{:?}", r.get_ref(i).unwrap()))
                    .collect::<Vec<_>>()
                    .join(" | "))
            })
            .unwrap()
            .collect::<Result<_, _>>()
            .unwrap();
        out.insert(t, rows);
    }
    out
}

/// The number of rows of each table.
pub fn row_counts(db: &Path) -> BTreeMap<String, usize> {
    dump(db).into_iter().map(|(t, r)| (t, r.len())).collect()
}
