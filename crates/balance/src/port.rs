//! Opening a serial port with given settings, finding its stable `/dev/serial/by-id` name, and
//! listing ports. USB adapters re-enumerate on reconnect (`ttyUSB0` becomes `ttyUSB1`); the by-id
//! name stays, so reopening prefers it.

use std::path::{Path, PathBuf};
use std::time::Duration;

use serialport::SerialPort;

use crate::settings::SerialSettings;

/// Where udev keeps stable names of USB serial devices.
pub const BY_ID_DIR: &str = "/dev/serial/by-id";

/// Open `path` with `settings`. The read timeout is set per read by the caller.
pub fn open(path: &str, settings: &SerialSettings) -> Result<Box<dyn SerialPort>, String> {
    serialport::new(path, settings.baud)
        .data_bits(settings.data_bits)
        .parity(settings.parity)
        .stop_bits(settings.stop_bits)
        .flow_control(settings.flow_control)
        .timeout(Duration::from_millis(10))
        .open()
        .map_err(|e| match e.kind() {
            serialport::ErrorKind::NoDevice => {
                format!("{e} (is the balance plugged in? `tintlab balance list` shows the ports)")
            }
            _ => e.to_string(),
        })
}

/// The `/dev/serial/by-id` entry that points at the same device as `path`, if any.
pub fn by_id_alias(path: &str) -> Option<PathBuf> {
    by_id_alias_in(Path::new(BY_ID_DIR), path)
}

pub fn by_id_alias_in(dir: &Path, path: &str) -> Option<PathBuf> {
    let target = std::fs::canonicalize(path).ok()?;
    let entries = std::fs::read_dir(dir).ok()?;
    entries
        .filter_map(Result::ok)
        .map(|e| e.path())
        .find(|p| std::fs::canonicalize(p).ok().as_ref() == Some(&target) && p.as_os_str() != path)
}

/// The names to try, in order, when reopening the port the user gave as `path`.
pub fn reopen_candidates(path: &str) -> Vec<String> {
    let mut out = Vec::new();
    if let Some(alias) = by_id_alias(path) {
        out.push(alias.to_string_lossy().into_owned());
    }
    out.push(path.to_string());
    out
}

/// A port the system knows about.
#[derive(Debug, Clone, serde::Serialize)]
pub struct PortEntry {
    pub path: String,
    /// The stable `/dev/serial/by-id` name, when there is one.
    pub by_id: Option<String>,
    pub kind: String,
}

/// The serial ports present (USB VID/PID need the `libudev` feature, which tintlab leaves off).
pub fn list() -> Result<Vec<PortEntry>, String> {
    let ports = serialport::available_ports().map_err(|e| e.to_string())?;
    Ok(ports
        .into_iter()
        .map(|p| {
            let kind = match p.port_type {
                serialport::SerialPortType::UsbPort(u) => {
                    format!("USB {:04x}:{:04x}", u.vid, u.pid)
                }
                serialport::SerialPortType::PciPort => "PCI".into(),
                serialport::SerialPortType::BluetoothPort => "Bluetooth".into(),
                serialport::SerialPortType::Unknown => "unknown".into(),
            };
            PortEntry {
                by_id: by_id_alias(&p.port_name).map(|a| a.to_string_lossy().into_owned()),
                path: p.port_name,
                kind,
            }
        })
        .collect())
}
