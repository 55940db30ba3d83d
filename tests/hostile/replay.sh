#!/bin/sh
# Replay every hostile-input case against the real binary and print, per case, the exit code
# and the first line of stderr. The cases, their crafted inputs (generated, nothing shipped)
# and their checks (exit code, message, no file changed that the command does not own, no
# exit 101/134, no hang) live in tests/cli_hostile.rs; this runs its table with the output shown.
set -eu
cd "$(dirname "$0")/../.."
exec cargo test --test cli_hostile replay_every_case -- --nocapture --test-threads 1
