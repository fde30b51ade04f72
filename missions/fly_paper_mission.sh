#!/usr/bin/env bash
# The main job: a SITL fleet of 4 flies the paper's mission through the whole stack — real
# processes, real MAVLink, real Zenoh — and the report is made from the .tlog files alone.
#   usage: bash missions/fly_paper_mission.sh [SCENARIO] [MISSION]    (hexa-* on the PATH)
#   the paper's own decoupled run instead: ... missions/scenarios/paper_scenario.yaml missions/plans/paper_helix.yaml
# Every step is an ordinary command a user could type; the run folder keeps every log.
set -euo pipefail
SCENARIO=${1:-missions/scenarios/fleet_flight.yaml}      # 4 rigid six-rotors resting on the ground
MISSION=${2:-missions/plans/paper_helix_fleet.yaml}   # the paper's helix and envelope, per-vehicle offsets
RUN=${RUN:-runs/main-$(date +%Y%m%d-%H%M%S)}
N=$(python3 -c "import yaml,sys; print(len(yaml.safe_load(open(sys.argv[1]))['vehicles']))" "$SCENARIO")
mkdir -p "$RUN"
LOGGER=
cleanup() {
    status=$?
    if [ -n "$LOGGER" ]; then kill -TERM "$LOGGER" 2>/dev/null || true; wait "$LOGGER" 2>/dev/null || true; fi
    if [ $status -ne 0 ] && [ -f "$RUN/fleet/launcher.log" ]; then
        echo "main job failed; the fleet says: $(tail -n 1 "$RUN/fleet/launcher.log")" >&2
    fi
    hexa-fleet down "$RUN/fleet" >/dev/null 2>&1 || true
    exit $status
}
trap cleanup EXIT
echo "== fleet of $N up ($SCENARIO), run folder $RUN"
UP_ARGS=()
# more than ten vehicles: instance 10's API link would send to 14540 + 10 = 14550, where the
# logger listens (autopilot/GROUND_LINK.md); move the API block out of its way
if [ "$N" -gt 10 ]; then UP_ARGS=(--api-remote-port 14600); fi
hexa-fleet up "$SCENARIO" --run-dir "$RUN/fleet" --speed max "${UP_ARGS[@]}"   # max: not paced to wall time
hexa-gcs log --out "$RUN/tlog" > "$RUN/logger.log" 2>&1 &
LOGGER=$!
echo "== upload $MISSION, arm, start"
hexa-gcs --all "$N" upload "$MISSION"
hexa-gcs --all "$N" arm
hexa-gcs --all "$N" start
hexa-gcs --all "$N" wait      # take-off, helix, landing: the mission ends resting on the ground
echo "== disarm, stop"
hexa-gcs --all "$N" disarm    # already disarmed after touchdown: accepted at once
kill -TERM "$LOGGER"; wait "$LOGGER" || true; LOGGER=
hexa-fleet down "$RUN/fleet"
echo "== report from the .tlog files"
hexa-gcs report "$RUN"/tlog/*.tlog --json "$RUN/report.json" --plots "$RUN/plots"
