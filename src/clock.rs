//! Times shown to people and the lab's "today": stored times stay UTC; what the CLI and the app
//! show is the lab's local time with its UTC offset, and "today" (lot expiry, a plan's date,
//! a sheet's print date) is the local date, the same rule the store applies when it refuses an
//! expired lot. `TZ` selects the zone as usual (tests pin it).

use chrono::{DateTime, Local, NaiveDate, Utc};

/// The lab's local date.
pub fn today() -> NaiveDate {
    Local::now().date_naive()
}

/// `t` in the local zone.
pub fn local(t: DateTime<Utc>) -> DateTime<Local> {
    t.with_timezone(&Local)
}

/// `2026-12-21 20:15 +01:00`: to the minute, with the zone's offset.
pub fn minute(t: DateTime<Utc>) -> String {
    local(t).format("%Y-%m-%d %H:%M %:z").to_string()
}

/// `2026-12-21 20:15:07 +01:00`: to the second, with the zone's offset.
pub fn second(t: DateTime<Utc>) -> String {
    local(t).format("%Y-%m-%d %H:%M:%S %:z").to_string()
}

/// `12-21 20:15`: the app's dense lists, local time (the screen names the zone once).
pub fn short(t: DateTime<Utc>) -> String {
    local(t).format("%m-%d %H:%M").to_string()
}

/// The local zone's offset now, e.g. `+01:00`, for a screen that names it once.
pub fn zone() -> String {
    Local::now().format("%:z").to_string()
}
