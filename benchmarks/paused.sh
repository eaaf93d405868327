#!/bin/bash
# Run a command with a long run's process group stopped (SIGSTOP, then SIGCONT), so that tests or CI on the
# same 2 cores neither slow it nor are slowed by it; each pause is appended to LOG as one line,
#   START_DATE START_TIME END_DATE END_TIME SECONDS s paused: COMMAND      (UTC)
# which benchmarks/own_wall.py subtracts from the run's segments. Never run two at once: the first to end
# resumes the run inside the other's pause.
#   bash benchmarks/paused.sh PGID_FILE LOG COMMAND [ARG ...]
# PGID_FILE holds the process group id of the run (a script started with setsid writes its $$ there).
set -u
PGID_FILE=${1:?PGID_FILE}; LOG=${2:?LOG}; shift 2
PG=$(cat "$PGID_FILE" 2>/dev/null)
alive() { [ -n "$PG" ] && kill -0 -- -"$PG" 2>/dev/null; }
t0=$(date +%s); s0=$(date -u '+%F %T')
if alive; then kill -STOP -- -"$PG"; trap 'kill -CONT -- -"$PG" 2>/dev/null' EXIT; fi
"$@"; rc=$?
if alive; then
  kill -CONT -- -"$PG"
  echo "$s0 $(date -u '+%F %T') $(( $(date +%s) - t0 )) s paused: $*" >> "$LOG"
fi
exit $rc
