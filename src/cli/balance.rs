//! `tintlab balance`: read, tare, zero, identify a laboratory balance on a serial port, list the
//! ports, and run a simulated balance on a pseudo-terminal.

use std::io::Write;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::{bail, Context as _, Result};
use clap::{Args, Subcommand, ValueEnum};
use serde_json::json;
use tintlab_balance::settings::{parse_data_bits, parse_flow, parse_parity, parse_stop_bits};
use tintlab_balance::{
    detect, parse_script_file, Balance, BalanceConfig, ProtocolKind, SerialBalance,
    SettingsOverride, SimConfig, SimulatedBalance, StabilityConfig, StableRule,
};

use super::{emit, Context};

#[derive(Debug, Args)]
pub struct BalanceArgs {
    #[command(subcommand)]
    pub command: BalanceCommand,
}

#[derive(Debug, Subcommand)]
pub enum BalanceCommand {
    /// Read the balance once (with --stable: wait for a stable reading).
    Read(ReadArgs),
    /// Tare the balance.
    Tare(PortArgs),
    /// Zero the balance.
    Zero(PortArgs),
    /// Ask the balance for its model and serial number.
    Identify(PortArgs),
    /// List the serial ports (with their stable /dev/serial/by-id names).
    List(ListArgs),
    /// Run a simulated balance on a pseudo-terminal and print the path to connect to.
    Simulate(SimulateArgs),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ProtocolChoice {
    /// Probe each protocol at its usual settings.
    Auto,
    /// Mettler Toledo MT-SICS (also Kern KCP).
    #[value(name = "mt-sics")]
    MtSics,
    /// Sartorius SBI.
    Sbi,
    /// Ohaus.
    Ohaus,
    /// A&D.
    And,
}

impl ProtocolChoice {
    fn kind(self) -> Option<ProtocolKind> {
        match self {
            ProtocolChoice::Auto => None,
            ProtocolChoice::MtSics => Some(ProtocolKind::MtSics),
            ProtocolChoice::Sbi => Some(ProtocolKind::Sbi),
            ProtocolChoice::Ohaus => Some(ProtocolKind::Ohaus),
            ProtocolChoice::And => Some(ProtocolKind::And),
        }
    }
}

#[derive(Debug, Args)]
pub struct PortArgs {
    /// The serial port (prefer /dev/serial/by-id/... names: they survive a reconnect).
    #[arg(long, value_name = "PATH", env = "TINTLAB_BALANCE_PORT")]
    pub port: String,
    /// The balance's protocol; `auto` probes each one.
    #[arg(long, value_enum, default_value = "auto")]
    pub protocol: ProtocolChoice,
    /// Baud rate, one of the standard rates 300 ... 230400 (default: the brand's usual one).
    #[arg(long, value_name = "N", value_parser = parse_baud)]
    pub baud: Option<u32>,
    /// Data bits: 7 or 8.
    #[arg(long, value_name = "BITS", value_parser = |s: &str| parse_data_bits(s.chars().next().unwrap_or(' ')))]
    pub data_bits: Option<tintlab_balance::settings::DataBits>,
    /// Parity: N, E or O.
    #[arg(long, value_name = "N|E|O", value_parser = |s: &str| parse_parity(s.chars().next().unwrap_or(' ')))]
    pub parity: Option<tintlab_balance::settings::Parity>,
    /// Stop bits: 1 or 2.
    #[arg(long, value_name = "BITS", value_parser = |s: &str| parse_stop_bits(s.chars().next().unwrap_or(' ')))]
    pub stop_bits: Option<tintlab_balance::settings::StopBits>,
    /// Flow control: none, xon (software) or rts (hardware).
    #[arg(long, value_name = "none|xon|rts", value_parser = parse_flow)]
    pub flow_control: Option<tintlab_balance::settings::FlowControl>,
    /// How long to wait for one reply, in milliseconds.
    #[arg(long, value_name = "MS", default_value_t = 1000)]
    pub timeout_ms: u64,
    /// Print one JSON document.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct ReadArgs {
    #[command(flatten)]
    pub port: PortArgs,
    /// Wait for a stable reading (see --stable-rule) instead of reading once.
    #[arg(long)]
    pub stable: bool,
    /// How long --stable waits, in seconds.
    #[arg(long, value_name = "S", default_value_t = 30.0)]
    pub stable_timeout_s: f64,
    /// tintlab's stability window: largest spread of the readings, in grams.
    #[arg(long, value_name = "G", default_value_t = 0.02)]
    pub spread_g: f64,
    /// tintlab's stability window: how long the readings must stay within the spread, in ms.
    #[arg(long, value_name = "MS", default_value_t = 1000)]
    pub window_ms: u64,
    /// Which verdict --stable waits for.
    #[arg(long, value_enum, default_value = "both")]
    pub stable_rule: RuleChoice,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RuleChoice {
    /// The balance's flag and tintlab's window.
    Both,
    /// The balance's flag only.
    Balance,
    /// tintlab's window only (for balances that rarely flag stable).
    Tintlab,
    /// Either.
    Either,
}

#[derive(Debug, Args)]
pub struct ListArgs {
    /// Print one JSON document.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// The protocol the simulated balance speaks.
    #[arg(long, value_enum)]
    pub protocol: SimProtocol,
    /// A script of pours and faults to play (format: docs/guide.md, "The balance simulator").
    #[arg(long, value_name = "FILE")]
    pub script: Option<PathBuf>,
    /// Where to create the stable name of the port (default: a new name in the temp directory).
    #[arg(long, value_name = "PATH")]
    pub link: Option<PathBuf>,
    /// Capacity, grams.
    #[arg(long, value_name = "G", default_value_t = 220.0)]
    pub capacity_g: f64,
    /// Readability (one digit), grams.
    #[arg(long, value_name = "G", default_value_t = 0.01)]
    pub resolution_g: f64,
    /// Time for a change of load to settle, ms.
    #[arg(long, value_name = "MS", default_value_t = 1500)]
    pub settle_ms: u64,
    /// Noise at the last digit, in digits.
    #[arg(long, value_name = "DIGITS", default_value_t = 1.0)]
    pub noise_digits: f64,
    /// Drift, grams per second.
    #[arg(long, value_name = "G_PER_S", default_value_t = 0.0)]
    pub drift_g_per_s: f64,
    /// Seed of the noise.
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
    /// SBI: send 22-character lines (with an identification field).
    #[arg(long)]
    pub sbi_22: bool,
    /// Exit when the script has finished (default: run until interrupted).
    #[arg(long)]
    pub exit_after_script: bool,
    /// Print the path as one JSON document.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SimProtocol {
    #[value(name = "mt-sics")]
    MtSics,
    Sbi,
    Ohaus,
    And,
}

pub fn run(args: &BalanceArgs, _ctx: &Context) -> Result<()> {
    match &args.command {
        BalanceCommand::Read(a) => read(a),
        BalanceCommand::Tare(a) => simple(a, "tare"),
        BalanceCommand::Zero(a) => simple(a, "zero"),
        BalanceCommand::Identify(a) => identify(a),
        BalanceCommand::List(a) => list(a),
        BalanceCommand::Simulate(a) => simulate(a),
    }
}

/// The serial rates balances use; anything else (0, a typo) is refused before the port opens.
const BAUD_RATES: [u32; 11] = [
    300, 600, 1200, 2400, 4800, 9600, 19200, 38400, 57600, 115200, 230400,
];

fn parse_baud(s: &str) -> Result<u32, String> {
    let list = || {
        BAUD_RATES
            .iter()
            .map(|b| b.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    };
    match s.trim().parse::<u32>() {
        Ok(b) if BAUD_RATES.contains(&b) => Ok(b),
        _ => Err(format!(
            "'{s}' is not a standard baud rate; use one of {} (the balance's manual or its menu shows its rate)",
            list()
        )),
    }
}

fn overrides(a: &PortArgs) -> SettingsOverride {
    SettingsOverride {
        baud: a.baud,
        data_bits: a.data_bits,
        parity: a.parity,
        stop_bits: a.stop_bits,
        flow_control: a.flow_control,
    }
}

/// Open the port with the chosen protocol, or detect it.
fn connect(
    a: &PortArgs,
    stability: Option<(StabilityConfig, StableRule)>,
) -> Result<SerialBalance> {
    let o = overrides(a);
    let (protocol, settings) = match a.protocol.kind() {
        Some(p) => (p, o.apply(p.default_settings())),
        None => {
            let d = detect(
                &a.port,
                &ProtocolKind::ALL,
                &o,
                Duration::from_millis(a.timeout_ms.clamp(100, 1000)),
            )
            .context("auto-detecting the balance protocol")?;
            tracing::info!(protocol = %d.protocol, settings = %d.settings, reply = %d.reply, "balance detected");
            (d.protocol, d.settings)
        }
    };
    let mut c = BalanceConfig::new(protocol);
    c.settings = settings;
    c.timeouts.reply = Duration::from_millis(a.timeout_ms.max(1));
    if let Some((s, r)) = stability {
        c.stability = s;
        c.stable_rule = r;
    }
    SerialBalance::open(&a.port, c).with_context(|| format!("opening the balance on {}", a.port))
}

fn read(a: &ReadArgs) -> Result<()> {
    if !(a.spread_g.is_finite() && a.spread_g >= 0.0) {
        bail!(
            "--spread-g must be a mass of at least 0 g, not {}",
            a.spread_g
        );
    }
    if !(a.stable_timeout_s.is_finite() && a.stable_timeout_s > 0.0 && a.stable_timeout_s <= 3600.0)
    {
        bail!(
            "--stable-timeout-s must be between 0 and 3600 s, not {}",
            a.stable_timeout_s
        );
    }
    let rule = match a.stable_rule {
        RuleChoice::Both => StableRule::Both,
        RuleChoice::Balance => StableRule::Balance,
        RuleChoice::Tintlab => StableRule::Tintlab,
        RuleChoice::Either => StableRule::Either,
    };
    let stab = StabilityConfig {
        spread_g: a.spread_g,
        window: Duration::from_millis(a.window_ms),
    };
    let mut b = connect(&a.port, Some((stab, rule)))?;
    let r = if a.stable {
        b.read_stable(Duration::from_secs_f64(a.stable_timeout_s))
    } else {
        b.read_now()
    }
    .with_context(|| format!("reading the balance on {}", a.port.port))?;
    let value = json!({
        "grams": r.grams,
        "stable": r.stable,
        "balance_stable": r.balance_stable,
        "protocol": r.protocol,
        "raw": r.raw,
        "timestamp": r.timestamp,
        "port": a.port.port,
        "settings": b.config().settings.to_string(),
    });
    let yn = |v: bool| if v { "stable" } else { "not stable" };
    emit(a.port.json, &value, || {
        format!(
            "{:.*} g  (tintlab: {}, balance: {})  via {} on {}  raw {:?}",
            r.decimals as usize,
            r.grams,
            yn(r.stable),
            yn(r.balance_stable),
            r.protocol,
            a.port.port,
            r.raw
        )
    })
}

fn simple(a: &PortArgs, what: &str) -> Result<()> {
    let mut b = connect(a, None)?;
    match what {
        "tare" => b.tare(),
        _ => b.zero(),
    }
    .with_context(|| format!("{what} on {}", a.port))?;
    let value = json!({ "done": what, "protocol": b.protocol(), "port": a.port });
    emit(a.json, &value, || {
        format!("{what}: done ({} on {})", b.protocol(), a.port)
    })
}

fn identify(a: &PortArgs) -> Result<()> {
    let mut b = connect(a, None)?;
    let id = b
        .identify()
        .with_context(|| format!("identifying the balance on {}", a.port))?;
    let settings = b.config().settings.to_string();
    let value = json!({
        "protocol": id.protocol,
        "model": id.model,
        "serial": id.serial,
        "raw": id.raw,
        "port": a.port,
        "settings": settings,
    });
    emit(a.json, &value, || {
        format!(
            "{} balance at {} ({settings})\nmodel:  {}\nserial: {}",
            id.protocol,
            a.port,
            id.model
                .as_deref()
                .unwrap_or("(the protocol has no model query)"),
            id.serial.as_deref().unwrap_or("(not reported)")
        )
    })
}

fn list(a: &ListArgs) -> Result<()> {
    let ports = tintlab_balance::port::list()
        .map_err(anyhow::Error::msg)
        .context("listing serial ports")?;
    emit(a.json, &json!({ "ports": ports }), || {
        if ports.is_empty() {
            "no serial ports found (plug the balance's cable in; USB adapters appear as /dev/ttyUSB* or /dev/ttyACM*)".into()
        } else {
            ports
                .iter()
                .map(|p| {
                    format!(
                        "{}  {}{}",
                        p.path,
                        p.kind,
                        p.by_id
                            .as_deref()
                            .map(|b| format!("  ({b})"))
                            .unwrap_or_default()
                    )
                })
                .collect::<Vec<_>>()
                .join("\n")
        }
    })
}

fn simulate(a: &SimulateArgs) -> Result<()> {
    let protocol = match a.protocol {
        SimProtocol::MtSics => ProtocolKind::MtSics,
        SimProtocol::Sbi => ProtocolKind::Sbi,
        SimProtocol::Ohaus => ProtocolKind::Ohaus,
        SimProtocol::And => ProtocolKind::And,
    };
    let sizes_ok =
        a.resolution_g > 0.0 && a.resolution_g <= 1.0 && a.capacity_g > 0.0 && a.capacity_g < 1e5;
    if !sizes_ok {
        bail!("--resolution-g must be in (0, 1] g and --capacity-g in (0, 100000) g");
    }
    let script = match &a.script {
        Some(p) => {
            parse_script_file(p).with_context(|| format!("reading the script {}", p.display()))?
        }
        None => Vec::new(),
    };
    let mut c = SimConfig::new(protocol);
    c.link = a.link.clone();
    c.capacity_g = a.capacity_g;
    c.resolution_g = a.resolution_g;
    c.settle = Duration::from_millis(a.settle_ms);
    c.noise_digits = a.noise_digits;
    c.drift_g_per_s = a.drift_g_per_s;
    c.seed = a.seed;
    c.sbi_id = a.sbi_22;
    let sim =
        SimulatedBalance::start(c).context("starting the simulated balance (pseudo-terminal)")?;
    let path = sim.path().display().to_string();
    let value = json!({ "path": path, "protocol": protocol });
    emit(a.json, &value, || {
        format!("simulated {protocol} balance: connect to {path}\n(e.g. tintlab balance read --port {path} --protocol {protocol})")
    })?;
    std::io::stdout().flush().ok();
    sim.handle().run_script(&script);
    if a.exit_after_script {
        return Ok(());
    }
    loop {
        std::thread::sleep(Duration::from_secs(3600));
    }
}
