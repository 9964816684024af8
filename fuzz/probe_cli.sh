#!/usr/bin/env bash
# Hostile-input probes of the command-line tools (dem_run, dem_predict):
# flags, candidates files, checkpoints and output folders. Each probe runs
# the real binary with a time limit and checks its exit status and, for a
# refusal, that nothing was written (no --out, no temporary beside it).
# Prints one line per probe; exits 1 when any probe's outcome is not the
# expected one.
#
#   fuzz/probe_cli.sh BIN_DIR        BIN_DIR holds dem_run and dem_predict
set -u
BIN="${1:?usage: fuzz/probe_cli.sh BIN_DIR}"
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
SCENE="$REPO/config/paper.yaml"
W="$(mktemp -d /tmp/loader_dem_probe.XXXXXX)"
trap 'rm -rf "$W"' EXIT
SMALL=(--set pile.count=60 --set pile.settle_time=0.2 --set output.force_rate=200 --set output.particle_rate=0)
fails=0
n=0

# probe NAME EXPECTED_RC CMD... ; a refusal (rc 2) must leave $W/out absent
# and no .out.* temporary beside it.
probe() {
  local name="$1" want="$2"
  shift 2
  rm -rf "$W/out" "$W"/.out.*
  timeout 120 "$@" >"$W/log" 2>&1
  local rc=$? extra=""
  if [ "$want" = 2 ] && { [ -e "$W/out" ] || compgen -G "$W/.out.*" >/dev/null; }; then extra=" (wrote output)"; fi
  n=$((n + 1))
  if [ "$rc" = "$want" ] && [ -z "$extra" ]; then
    printf '%-34s ok   rc %s: %s\n' "$name" "$rc" "$(grep -v '^dem_predict: \(preparing\|running\)' "$W/log" | tail -1 | cut -c1-160)"
  else
    fails=$((fails + 1))
    printf '%-34s FAIL expected rc %s, got %s%s: %s\n' "$name" "$want" "$rc" "$extra" "$(tail -1 "$W/log" | cut -c1-200)"
  fi
}

cand() { printf '%s\n' "$@" >"$W/c.yaml"; }
P=("$BIN/dem_predict" "$SCENE" --candidates "$W/c.yaml" --out "$W/out" --no-plot "${SMALL[@]}")

# --- dem_predict: the candidates file
cand '- {id: a, motion: {depth: 0.04}}'
probe predict_baseline 0 "${P[@]}"
: >"$W/c.yaml"; probe cand_empty_file 2 "${P[@]}"
cand '{id: a, motion: {depth: 0.04}}'; probe cand_map_not_list 2 "${P[@]}"
cand '- 3'; probe cand_scalar_entry 2 "${P[@]}"
cand '- {motion: {depth: 0.04}}'; probe cand_no_id 2 "${P[@]}"
cand '- {id: ../x, motion: {depth: 0.04}}'; probe cand_id_dotdot 2 "${P[@]}"
cand '- {id: a/b, motion: {depth: 0.04}}'; probe cand_id_slash 2 "${P[@]}"
cand '- {id: "", motion: {depth: 0.04}}'; probe cand_id_empty 2 "${P[@]}"
cand '- {id: ".", motion: {depth: 0.04}}'; probe cand_id_dot 2 "${P[@]}"
cand '- {id: [a], motion: {depth: 0.04}}'; probe cand_id_list 2 "${P[@]}"
cand '- {id: summary.json, motion: {depth: 0.04}}'; probe cand_id_output_name 2 "${P[@]}"
cand '- {id: a, motion: {depth: 0.04}}' '- {id: a, motion: {depth: 0.05}}'; probe cand_id_twice 2 "${P[@]}"
cand '- {id: a, id: b, motion: {depth: 0.04}}'; probe cand_duplicate_key 2 "${P[@]}"
cand '- {id: a, motion: [1, 2]}'; probe cand_motion_list 2 "${P[@]}"
cand '- {id: a, motion: {depth: .nan}}'; probe cand_depth_nan 2 "${P[@]}"
cand '- {id: a, motion: {depth: 1e308}}'; probe cand_depth_huge 2 "${P[@]}"
# A quoted number is read as yaml-cpp reads it, as in a scene file (test_scene's ListRowsAsTheTreeReadsThem).
cand '- {id: a, motion: {depth: "0.04"}}'; probe cand_depth_string_read_as_a_number 0 "${P[@]}"
cand '- {id: a, motion: {depth: {x: 1}}}'; probe cand_depth_map 2 "${P[@]}"
cand '- {id: a, motion: {nope: 1}}'; probe cand_unknown_motion_key 2 "${P[@]}"
cand '- {id: a, motion: {depth: 0.04}, extra: 1}'; probe cand_unknown_entry_key 2 "${P[@]}"
cand '- {id: a, motion: {penetration_speed: 0}}'; probe cand_speed_zero 2 "${P[@]}"
cand '- {id: a, motion: {penetration_speed: -0.0}}'; probe cand_speed_minus_zero 2 "${P[@]}"
cand '- {id: a, motion: {penetration_speed: 4.9e-324}}'; probe cand_speed_denormal 2 "${P[@]}"
cand '- {id: a, motion: {plan: waypoints, waypoints: [[0, 0, 0, 0], [1e300, 0.1, 0, 0]]}}'
probe cand_waypoint_time_huge 2 "${P[@]}"
cand '- {id: a, motion: {plan: waypoints, waypoints: [[0, 0, 0, 0], [.inf, 0.1, 0, 0]]}}'
probe cand_waypoint_time_inf 2 "${P[@]}"
cand '- {id: a, motion: {plan: waypoints, waypoints: [[-1e300, 0, 0, 0], [1, 0.1, 0, 0]]}}'
probe cand_waypoint_time_negative 2 "${P[@]}"
cand '- {id: a, motion: {plan: waypoints, waypoints: []}}'; probe cand_waypoints_empty 2 "${P[@]}"
cand '- {id: a, motion: {plan: waypoints, waypoints: [[0, 0, 0]]}}'; probe cand_waypoint_short_row 2 "${P[@]}"
cand '- {id: a, motion: {plan: waypoints, waypoints: {a: 1}}}'; probe cand_waypoints_map 2 "${P[@]}"
python3 -c "
import sys
print('- {id: a, motion: {plan: waypoints, waypoints: [' + ', '.join('[%g, 0.2, 0.1, 0]' % (i * 1e-3) for i in range(200000)) + ']}}')" >"$W/c.yaml"
probe cand_200000_waypoints 2 "${P[@]}"
python3 -c "
for i in range(1025): print('- {id: c%d, motion: {depth: 0.04}}' % i)" >"$W/c.yaml"
probe cand_1025_entries 2 "${P[@]}"
# Nested aliases: 10 levels of 10 copies each, 1e10 values once expanded.
bomb() {
  python3 -c "
parts = ['&a0 [0, 0, 0, 0]'] + ['&a%d [' % i + ', '.join(['*a%d' % (i - 1)] * 10) + ']' for i in range(1, 11)]
print('$1' % ('[' + ', '.join(parts) + ']'))"
}
bomb '- {id: a, motion: {plan: waypoints, waypoints: %s}}' >"$W/c.yaml"
probe cand_alias_bomb 2 "${P[@]}"
python3 -c "print('- {id: a, motion: {depth: ' + '[' * 100000 + ']' * 100000 + '}}')" >"$W/c.yaml"
probe cand_deep_nesting 2 "${P[@]}"
head -c 17000000 /dev/zero | tr '\0' ' ' >"$W/c.yaml"; probe cand_17MB 2 "${P[@]}"
printf '\xff\xfe\x00- {id: a}' >"$W/c.yaml"; probe cand_binary 2 "${P[@]}"
mkdir -p "$W/cdir"; probe cand_is_dir 2 "$BIN/dem_predict" "$SCENE" --candidates "$W/cdir" --out "$W/out" "${SMALL[@]}"
mkfifo "$W/cfifo"; probe cand_is_fifo 2 "$BIN/dem_predict" "$SCENE" --candidates "$W/cfifo" --out "$W/out" "${SMALL[@]}"
probe cand_is_dev_zero 2 "$BIN/dem_predict" "$SCENE" --candidates /dev/zero --out "$W/out" "${SMALL[@]}"

# --- dem_predict: flags
cand '- {id: a, motion: {depth: 0.04}}'
for t in 0 -1 65 1e9 abc 2.5 ''; do probe "threads_'$t'" 2 "${P[@]}" --threads "$t"; done
for x in nan inf -1 1e308 -0x1p1 ''; do probe "extra_time_'$x'" 2 "${P[@]}" --extra-time "$x"; done
probe extra_time_minus_zero_ok 0 "${P[@]}" --extra-time -0
for x in nan -1 0; do probe "max_total_'$x'" 2 "${P[@]}" --max-total-seconds "$x"; done
# strtod's hex is read as a number (0x2 = 2 threads), harmless.
probe threads_hex_read_as_a_number 0 "${P[@]}" --threads 0x2
probe flag_without_value 2 "${P[@]}" --threads
probe set_bad 2 "${P[@]}" --set time.dt=nan
probe settle_over_budget 2 "${P[@]}" --set time.dt=1e-9 --set pile.settle_time=0.5
probe settle_over_budget_from 2 "${P[@]}" --set time.dt=1e-9 --set pile.settle_time=0.5 --from "$W/junk.ckpt"
probe set_not_kv 2 "${P[@]}" --set time.dt

# --- dem_predict: --from
probe from_missing 2 "${P[@]}" --from "$W/nope.ckpt"
probe from_dir 2 "${P[@]}" --from "$W/cdir"
probe from_fifo 2 "${P[@]}" --from "$W/cfifo"
probe from_dev_zero 2 "${P[@]}" --from /dev/zero
probe from_a_yaml 2 "${P[@]}" --from "$SCENE"
head -c 100 /dev/urandom >"$W/junk.ckpt"; probe from_junk 2 "${P[@]}" --from "$W/junk.ckpt"

# --- dem_predict: --out
: >"$W/afile"; probe out_is_file 2 "$BIN/dem_predict" "$SCENE" --candidates "$W/c.yaml" --out "$W/afile" "${SMALL[@]}"
probe out_is_dev_null 2 "$BIN/dem_predict" "$SCENE" --candidates "$W/c.yaml" --out /dev/null "${SMALL[@]}"
probe out_is_root 2 "$BIN/dem_predict" "$SCENE" --candidates "$W/c.yaml" --out / "${SMALL[@]}"
ln -sfn "$W/cdir" "$W/olink"; probe out_is_link 2 "$BIN/dem_predict" "$SCENE" --candidates "$W/c.yaml" --out "$W/olink" "${SMALL[@]}"
mkdir -p "$W/foreign"; : >"$W/foreign/mine.txt"
probe out_foreign_folder 2 "$BIN/dem_predict" "$SCENE" --candidates "$W/c.yaml" --out "$W/foreign" "${SMALL[@]}"
[ -e "$W/foreign/mine.txt" ] || { echo "out_foreign_folder: FAIL mine.txt removed"; fails=$((fails + 1)); }
probe out_is_candidates 2 "$BIN/dem_predict" "$SCENE" --candidates "$W/out/summary.json" --out "$W/out" "${SMALL[@]}"

# --- dem_run: flags and --out
R=("$BIN/dem_run" "$SCENE" --out "$W/out" "${SMALL[@]}" --set time.duration=0.3)
probe run_baseline 0 "${R[@]}"
for x in nan -1 0 abc 1e400; do probe "run_max_steps_'$x'" 2 "${R[@]}" --max-steps "$x"; done
for x in nan -1 inf; do probe "run_progress_'$x'" 2 "${R[@]}" --progress-every "$x"; done
probe run_duration_huge 2 "${R[@]}" --set time.duration=1e9
probe run_duration_nan 2 "${R[@]}" --set time.duration=nan
probe run_duration_negative 2 "${R[@]}" --set time.duration=-1
probe run_scene_dir 2 "$BIN/dem_run" "$W/cdir" --out "$W/out"
probe run_scene_fifo 2 "$BIN/dem_run" "$W/cfifo" --out "$W/out"
probe run_scene_dev_zero 2 "$BIN/dem_run" /dev/zero --out "$W/out"
bomb 'motion: {plan: waypoints, waypoints: %s}' >"$W/s.yaml"
probe run_scene_alias_bomb 2 "$BIN/dem_run" "$W/s.yaml" --out "$W/out"
python3 -c "print('pile: ' + '[' * 100000 + ']' * 100000)" >"$W/s.yaml"
probe run_scene_deep_nesting 2 "$BIN/dem_run" "$W/s.yaml" --out "$W/out"
printf 'pile:\n  count: 60\npile:\n  count: 70\n' >"$W/s.yaml"
probe run_scene_duplicate_key 2 "$BIN/dem_run" "$W/s.yaml" --out "$W/out"
printf -- '- pile\n' >"$W/s.yaml"; probe run_scene_list_root 2 "$BIN/dem_run" "$W/s.yaml" --out "$W/out"
: >"$W/s.yaml"; probe run_scene_empty 2 "$BIN/dem_run" "$W/s.yaml" --out "$W/out"
head -c 134217729 /dev/zero | tr '\0' '#' >"$W/s.yaml"; probe run_scene_over_128MiB 2 "$BIN/dem_run" "$W/s.yaml" --out "$W/out"
rm -f "$W/s.yaml"
probe run_out_dev_null 2 "$BIN/dem_run" "$SCENE" --out /dev/null "${SMALL[@]}"
# --engine: an empty or unknown name is refused at once (the empty one ran
# the own engine; an unknown one left an empty --out behind).
probe run_engine_empty 2 "${R[@]}" --engine ''
probe run_engine_unknown 2 "${R[@]}" --engine foo
probe run_engine_lammps 2 "${R[@]}" --engine lammps
probe run_out_is_file 2 "$BIN/dem_run" "$SCENE" --out "$W/afile" "${SMALL[@]}"

# --- Round 18: classes not probed above. Each states what it expects.
# Scenes as text: a BOM with CRLF line ends is YAML (0), a tab indent is not
# (2), a file of comments is an empty document (2), binary junk and a NUL
# byte are not YAML (2), a 100 MB comment is read and refused (2).
RS=("$BIN/dem_run" "$W/s.yaml" --out "$W/out" "${SMALL[@]}" --set time.duration=0.05)
printf '\xef\xbb\xbfpile:\r\n  count: 60\r\n' >"$W/s.yaml"; probe run_scene_bom_crlf_ok 0 "${RS[@]}"
printf 'pile:\n\tcount: 60\n' >"$W/s.yaml"; probe run_scene_tab_indent 2 "${RS[@]}"
printf '# one\n# two\n' >"$W/s.yaml"; probe run_scene_only_comments 2 "${RS[@]}"
head -c 65536 /dev/urandom >"$W/s.yaml"; probe run_scene_binary_junk 2 "${RS[@]}"
printf 'pile:\n  count: 6\0000\n' >"$W/s.yaml"; probe run_scene_nul_byte 2 "${RS[@]}"
{ printf '#'; head -c 100000000 /dev/zero | tr '\0' 'x'; printf '\n'; } >"$W/s.yaml"; probe run_scene_100MB_comment 2 "${RS[@]}"
rm -f "$W/s.yaml"
# Two listed discs on one centre have no contact direction (the guard
# stopped the run at t = 0 on an energy jump, exit 1): refused naming the row.
printf 'particles:\n  source: list\n  list: [[1.0, 0.2, 0.01, 0, 0, 0], [1.0, 0.2, 0.01, 0, 0, 0]]\nbucket: {enabled: false}\nmotion: {plan: none}\ntime: {duration: 0.05}\n' >"$W/s.yaml"
probe run_list_same_centre 2 "$BIN/dem_run" "$W/s.yaml" --out "$W/out"
# Past physical sizes and speeds (forces.csv, energy.csv got inf and NaN).
printf 'particles:\n  source: list\n  list: [[1.0, 0.2, 0.01, 1e300, 0, 0], [0.5, 0.2, 0.01, 0, 0, 0]]\nbucket: {enabled: false}\nmotion: {plan: none}\ntime: {duration: 0.05}\n' >"$W/s.yaml"
probe run_list_speed_1e300 2 "$BIN/dem_run" "$W/s.yaml" --out "$W/out"
probe run_bucket_point_1e300 2 "${R[@]}" --set 'bucket.shape=[[0, 0], [-1e300, 0], [-1e300, 1e300]]'
probe run_wall_point_1e300 2 "${R[@]}" --set 'walls=[[[-0.5, 0], [1e300, 0]]]'
probe run_waypoint_pose_1e300 2 "${R[@]}" --set motion.plan=waypoints --set 'motion.waypoints=[[0, 0, 0.05, 0], [1, 1e300, 0.05, 0]]' 
# Lists the scene's source or plan does not use are still checked.
probe run_unused_list_bad_row 2 "${R[@]}" --set 'particles.list=[[1, 2]]'
probe run_unused_waypoints_bad_row 2 "${R[@]}" --set 'motion.waypoints=[[0, 1]]'
rm -f "$W/s.yaml"
# Scene paths: a dangling link, a link to a folder, /proc/self/mem, the scene as --out.
ln -sfn "$W/nowhere.yaml" "$W/dangling.yaml"; probe run_scene_dangling_link 2 "$BIN/dem_run" "$W/dangling.yaml" --out "$W/out"
ln -sfn "$W/cdir" "$W/dirlink.yaml"; probe run_scene_link_to_dir 2 "$BIN/dem_run" "$W/dirlink.yaml" --out "$W/out"
probe run_scene_proc_self_mem 2 "$BIN/dem_run" /proc/self/mem --out "$W/out"
cp "$SCENE" "$W/scene_copy.yaml"
probe run_out_is_the_scene 2 "$BIN/dem_run" "$W/scene_copy.yaml" --out "$W/scene_copy.yaml" "${SMALL[@]}"
cmp -s "$SCENE" "$W/scene_copy.yaml" || { echo "run_out_is_the_scene: FAIL the scene changed"; fails=$((fails + 1)); }
# Overrides: malformed, unknown, wrong types, integers past int64, hex and
# octal where an integer is expected; '1e2' is the integer 100 (0).
for s in '=1' 'pile.=1' '.count=1' 'pile=5' 'nope.key=1' 'pile.count' 'pile.count=[60]' 'pile.count={a: 1}' \
         'pile.count=abc' 'pile.count=0x3c' 'pile.count=99999999999999999999' 'pile.count=-0' 'pile.count=60.5' \
         'time.dt=4.9e-324' 'time.dt=-0' 'time.duration=.inf' 'material.k_n=1e308' 'pile.packing=[hex]' \
         'sleep.enabled=2'; do
  probe "run_set_'$s'" 2 "${R[@]}" --set "$s"
done
probe run_set_int_as_1e2_ok 0 "${R[@]}" --set pile.count=1e2 --set time.duration=0.02
# The same key twice: the last wins (scripts append theirs after the user's).
probe run_set_same_key_twice_last_wins 0 "${R[@]}" --set pile.count=10 --set pile.count=60
grep -q '"particle_count_start": 60,' "$W/out/summary.json" 2>/dev/null ||
  { echo "run_set_same_key_twice_last_wins: FAIL not 60 discs"; fails=$((fails + 1)); }
# particles.csv bounded as the steps are: 2000 discs at 1e5 Hz for 1 s is
# 2e8 rows (about 14 GB), refused before building unless --force.
probe run_particle_rows_huge 2 "$BIN/dem_run" "$SCENE" --out "$W/out" --set output.particle_rate=1e5 --set pile.count=2000 --set time.duration=1
# More force samples than DEM steps: named by its key before anything is built.
probe run_force_rate_above_1_over_dt 2 "${R[@]}" --set output.force_rate=200000
probe predict_force_rate_above_1_over_dt 2 "${P[@]}" --set output.force_rate=200000
# Refused after settling (the discs fall through a floorless pile): no --out
# folder left behind, also a nested missing one; a folder that existed stays.
NOFLOOR=(--set 'walls=[[[0.5, 0], [0.5, 1]]]' --set pile.count=30 --set pile.settle_time=1.5)
probe run_refused_after_settling 2 "$BIN/dem_run" "$SCENE" --out "$W/out" "${SMALL[@]}" "${NOFLOOR[@]}"
probe run_refused_after_settling_nested 2 "$BIN/dem_run" "$SCENE" --out "$W/out/a/b" "${SMALL[@]}" "${NOFLOOR[@]}"
mkdir -p "$W/existing"
probe run_refused_after_settling_existing 2 "$BIN/dem_run" "$SCENE" --out "$W/existing" "${SMALL[@]}" "${NOFLOOR[@]}"
[ -d "$W/existing" ] || { echo "run_refused_after_settling_existing: FAIL the folder went"; fails=$((fails + 1)); }
# No permission, as user nobody: an --out under a read-only folder, a scene
# it cannot read.
if command -v setpriv >/dev/null && [ "$(id -u)" = 0 ]; then
  NB=(setpriv --reuid=65534 --regid=65534 --clear-groups)
  chmod 755 "$W"; mkdir -p "$W/ro"; chmod 555 "$W/ro"; cp "$SCENE" "$W/secret.yaml"; chmod 600 "$W/secret.yaml"
  probe nobody_out_read_only 2 "${NB[@]}" "$BIN/dem_run" "$SCENE" --out "$W/ro/out" "${SMALL[@]}"
  probe nobody_scene_unreadable 2 "${NB[@]}" "$BIN/dem_run" "$W/secret.yaml" --out "$W/out"
  probe nobody_predict_out_read_only 2 "${NB[@]}" "$BIN/dem_predict" "$SCENE" --candidates "$W/c.yaml" --out "$W/ro/out"
  chmod 700 "$W"
fi
# dem_predict: ids that become a folder and a candidates.csv field. Spaces and
# UTF-8 are names (0); ',' and '"' would shift candidates.csv's columns, bytes
# that are not UTF-8 made a result no rerun could replace (2).
cand '- {id: "deep 60 \u00e9", motion: {depth: 0.04}}'; probe cand_id_space_unicode_ok 0 "${P[@]}"
cand '- {id: "a,b", motion: {depth: 0.04}}'; probe cand_id_comma 2 "${P[@]}"
cand "- {id: 'q\"x', motion: {depth: 0.04}}"; probe cand_id_quote 2 "${P[@]}"
printf -- '- {id: "a\xffb", motion: {depth: 0.04}}\n' >"$W/c.yaml"; probe cand_id_not_utf8 2 "${P[@]}"
cand '- {id: "   ", motion: {depth: 0.04}}'; probe cand_id_blank_ok 0 "${P[@]}"
cand '# only a comment'; probe cand_only_comments 2 "${P[@]}"
printf '\xef\xbb\xbf- {id: a, motion: {depth: 0.04}}\r\n' >"$W/c.yaml"; probe cand_bom_crlf_ok 0 "${P[@]}"
# A motion key the candidate's plan does not read (waypoints without plan:
# waypoints ran the scene's scoop, unsaid), and a scene without a bucket
# (every candidate the same run): exit 2 naming the key.
cand '- {id: a, motion: {waypoints: [[0, 0, 0, 0], [1, 0.1, 0, 0]]}}'; probe cand_waypoints_without_plan 2 "${P[@]}"
cand '- {id: a, motion: {plan: none, depth: 0.1}}'; probe cand_scoop_key_on_plan_none 2 "${P[@]}"
cand '- {id: a, motion: {depth: 0.04}}'; probe cand_scene_without_bucket 2 "${P[@]}" --set bucket.enabled=false
# One bad candidate among good ones: exit 2 naming it, nothing written.
cand '- {id: a, motion: {depth: 0.04}}' '- {id: b, motion: {depth: .nan}}' '- {id: c, motion: {depth: 0.05}}'
probe cand_one_bad_among_good 2 "${P[@]}"
grep -q "candidates\[1\] (id 'b')" "$W/log" || { echo "cand_one_bad_among_good: FAIL not named"; fails=$((fails + 1)); }
# An --out the outputs cannot be made under: a name too long beside its
# temporary, a path past PATH_MAX with the candidate's forces.csv (exit 1
# after the whole batch before; now 2 before anything runs, no folder left).
cand "- {id: $(printf 'i%.0s' $(seq 250)), motion: {depth: 0.04}}"
probe out_name_too_long 2 "$BIN/dem_predict" "$SCENE" --candidates "$W/c.yaml" --out "$W/out$(printf 'a%.0s' $(seq 250))" "${SMALL[@]}"
probe out_path_past_path_max 2 "$BIN/dem_predict" "$SCENE" --candidates "$W/c.yaml" --out "$W/out/$(printf 'd/%.0s' $(seq 1900))x" "${SMALL[@]}"
cand '- {id: a, motion: {depth: 0.04}}'
probe from_proc_self_mem 2 "${P[@]}" --from /proc/self/mem
probe from_dangling_link 2 "${P[@]}" --from "$W/dangling.yaml"

# --- scripts: plan_scoop's options (exit 2 before anything runs, or
# dem_predict's exit 2 passed through with nothing left in --out), the plot
# scripts on a missing, empty or damaged result folder (exit 2, one line).
PS=(env LOADER_DEM_BIN="$BIN" /usr/bin/python3 "$REPO/scripts/plan_scoop" --quick --no-live --out "$W/out")
for x in '--fill nan' '--fill 0' '--fill 2' '--threads 0' '--threads 1e3' '--share-tolerance inf' \
         '--share-tolerance -1' '--port 70000' '--set time.dt=nan' '--set nope=1'; do
  # shellcheck disable=SC2086
  probe "plan_scoop_'$x'" 2 "${PS[@]}" $x
done
probe plan_scoop_out_dev_null 2 env LOADER_DEM_BIN="$BIN" /usr/bin/python3 "$REPO/scripts/plan_scoop" --quick --no-live --out /dev/null
# calibrate_repose: NaN, zero and out-of-range options exit 2 before any run
# (--target nan iterated to --max-iter; --seeds 0 exited 1).
for x in '--target nan' '--tol -1' '--max-iter 0' '--slope-deg 95' '--settle-time inf' '--seeds 0' '--scan a,b' '--scan nan'; do
  # shellcheck disable=SC2086
  probe "calibrate_repose_'$x'" 2 /usr/bin/python3 "$REPO/scripts/calibrate_repose" --out "$W/out" $x
done
# scripts/demo: anything but --set pairs exits 2 before the build (a typo
# was passed to dem_run only after the build's minutes).
probe demo_unknown_switch 2 bash "$REPO/scripts/demo" --quik
probe demo_set_without_value 2 bash "$REPO/scripts/demo" --set
probe demo_set_not_kv 2 bash "$REPO/scripts/demo" --set pile.count
mkdir -p "$W/empty"; printf 'not json' >"$W/damaged.json"; mkdir -p "$W/damaged"; cp "$W/damaged.json" "$W/damaged/summary.json"
for sc in plot_paper.py plot_candidates.py plot_energy.py plot_science.py; do
  for d in "$W/nope" "$W/empty" "$W/damaged" /dev/null; do
    probe "${sc%.py}_$(basename "$d")" 2 /usr/bin/python3 "$REPO/scripts/$sc" "$d"
  done
done

# --- bag_predict (needs the workspace sourced): options; the bags
# themselves are fuzz/bag/bag_fuzz.py's.
if [ -x "$BIN/bag_predict" ]; then
  IN="$REPO/fuzz/bag/corpus/receive-time-500.bag"
  G=("$BIN/bag_predict" "$IN" "$W/out" --set pile.count=60 --set pile.settle_time=0.2)
  probe bag_same_frames 2 "${G[@]}" --source tf --pile-frame a --bucket-frame a
  probe bag_empty_frame 2 "${G[@]}" --source tf --pile-frame ''
  probe bag_rate_huge 2 "${G[@]}" --rate 1e300
  probe bag_rate_nan 2 "${G[@]}" --rate nan
  probe bag_extra_huge 2 "${G[@]}" --extra 1e6
  probe bag_max_duration_tiny 2 "${G[@]}" --max-duration 1e-300
  probe bag_read_timeout_zero 2 "${G[@]}" --read-timeout 0
  probe bag_set_bad 2 "${G[@]}" --set time.dt=nan
  probe bag_settle_over_budget 2 "${G[@]}" --set time.dt=1e-9
  probe bag_in_is_out 2 "$BIN/bag_predict" "$IN" "$IN"
  probe bag_in_fifo 2 "$BIN/bag_predict" "$W/cfifo" "$W/out"
  probe bag_in_dir 2 "$BIN/bag_predict" "$W/cdir" "$W/out"
  probe bag_out_dev_null 2 "$BIN/bag_predict" "$IN" /dev/null
  # Every option with NaN, infinities, zero, negative, junk and a missing value.
  for x in '--rate 0' '--rate -0' '--rate -5' '--rate inf' '--rate 1e6' '--rate 10x' '--filter-cutoff nan' \
           '--filter-cutoff -1' '--extra -1' '--extra inf' '--max-speed 0' '--max-speed nan' '--max-angular-rate inf' \
           '--max-angular-rate -1' '--max-duration 0' '--max-duration 1e9' '--read-timeout -1' '--read-timeout 1e7' \
           '--source foo' '--rate' '--set nope=1' '--set time.dt' '--set pile.count=[1]'; do
    # shellcheck disable=SC2086
    probe "bag_'$x'" 2 "${G[@]}" $x
  done
  probe bag_scene_dev_zero 2 "${G[@]}" --scene /dev/zero
  probe bag_scene_dir 2 "${G[@]}" --scene "$W/cdir"
  probe bag_scene_fifo 2 "${G[@]}" --scene "$W/cfifo"
  probe bag_three_files 2 "$BIN/bag_predict" "$IN" "$W/out" "$W/third"
  probe bag_in_proc_self_mem 2 "$BIN/bag_predict" /proc/self/mem "$W/out"
  probe bag_in_dev_zero 2 "$BIN/bag_predict" /dev/zero "$W/out"
  probe bag_out_dangling_link 2 "$BIN/bag_predict" "$IN" "$W/dangling.yaml"
  probe bag_out_in_missing_folder 2 "$BIN/bag_predict" "$IN" "$W/out/no/such/out.bag"
fi

echo "$fails of $n probe(s) failed"
[ "$fails" = 0 ]
