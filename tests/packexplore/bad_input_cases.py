"""The bad inputs that ``test_bad_inputs.py`` feeds the CLI, one ``Case`` each, by what is bad:
scenario keys and files, run flags, the map command and map files, recordings, results files
and sweep grids. A placeholder such as ``{ROW}`` in a file's content stands for a file that takes
a run to make; the test's ``materials`` fixture fills it in.
"""

from __future__ import annotations

import os
import tomllib
from dataclasses import dataclass, field

import tomli_w

TINY = """name = "tiny"
[map]
width = 80
height = 80
obstacles = 3
[run]
max_iterations = 3
"""

PGM = b"P5\n64 64\n255\n" + bytes([254] * 64 * 64)


def _scenario(extra: str) -> str:
    """TINY with the keys of the TOML ``extra`` merged in."""
    data = tomllib.loads(TINY)
    for key, value in tomllib.loads(extra).items():
        if isinstance(value, dict) and isinstance(data.get(key), dict):
            data[key].update(value)
        else:
            data[key] = value
    return tomli_w.dumps(data)


@dataclass(frozen=True)
class Case:
    """One bad input: the command line, extra files, and a text the message must contain."""

    argv: tuple[str, ...]
    needle: str
    files: dict[str, str | bytes] = field(default_factory=dict)
    code: int = 2


CASES: dict[str, Case] = {}


def case(name: str, argv: str | tuple[str, ...], needle: str, code: int = 2, **files: str | bytes) -> None:
    assert name not in CASES, name
    args = tuple(argv.split()) if isinstance(argv, str) else argv
    CASES[name] = Case(args, needle, {key.replace("__", "."): value for key, value in files.items()}, code)


# ---- scenario keys: each is refused by `check` and by `run` alike (one validation) ----
SCENARIO_KEYS = {
    "map-width-small": ("[map]\nwidth = 8", "[map] width=8"),
    "map-width-float": ("[map]\nwidth = 1e9", "[map] width = 1000000000.0: expected an integer"),
    "map-height-negative": ("[map]\nheight = -1", "[map] height=-1"),
    "map-too-many-cells": ("[map]\nwidth = 100000\nheight = 100000", "width*height at most 8192^2"),
    "map-generator": ("[map]\ngenerator = 'caves'", "[map] generator='caves'"),
    "map-seed-negative": ("[map]\nseed = -1", "[map] seed=-1: an integer >= 0"),
    "map-seed-huge": ("[map]\nseed = 9223372036854775807\nobstacles = -2", "[map] obstacles=-2"),
    "map-obstacles-many": ("[map]\nobstacles = 1000000000", "[map] obstacles=1000000000"),
    "map-start-short": ("[map]\nstart = [1.0]", "[map] start = [1.0]: expected a list of 2"),
    "map-start-outside": ("[map]\nstart = [1e9, 1e9]", "[map] start="),
    "map-start-nan": ("[map]\nstart = [nan, 3.0]", "[map] start = [nan, 3.0]"),
    "map-polygon-short": ("[map]\npolygons = [[[1.0, 2.0]]]", "[map] polygons"),
    "map-path-suffix": ("[map]\npath = 'map.txt'", "[map] path='map.txt'"),
    "map-path-missing": ("[map]\npath = 'missing.yaml'", "[map] path = 'missing.yaml': no such file"),
    "map-scale-zero": ("[map]\nscale = 0", "[map] scale=0"),
    "map-scale-inf": ("[map]\nscale = inf", "[map] scale = inf: expected a finite number"),
    "map-threshold": ("[map]\nthreshold = 2", "[map] threshold=2"),
    "map-ppm-nan": ("[map]\npixels_per_metre = nan", "[map] pixels_per_metre = nan"),
    "pack-count-zero": ("[pack]\ncount = 0", "[pack] count=0"),
    "pack-count-huge": ("[pack]\ncount = 1000000", "[pack] count=1000000: an integer from 1 to 256"),
    "pack-count-float": ("[pack]\ncount = 2.5", "[pack] count = 2.5: expected an integer"),
    "pack-count-bool": ("[pack]\ncount = true", "[pack] count = True: expected an integer"),
    "pack-radius-zero": ("[pack]\nradius = 0", "[pack] radius=0"),
    "pack-radius-inf": ("[pack]\nradius = inf", "[pack] radius = inf"),
    "pack-radius-nan": ("[pack]\nradius = nan", "[pack] radius = nan"),
    "pack-speed-negative": ("[pack]\nmax_speed = -1", "[pack] max_speed=-1"),
    "pack-spacing-small": ("[pack]\nspacing = 1", "[pack] spacing=1"),
    "pack-speed-tiny": ("[pack]\nmax_speed = 1e-6", "[pack] max_speed=1e-06: a number in [0.1, 1e+06]"),
    "pack-starts-count": ("[pack]\ncount = 2\nstarts = [[10.0, 10.0]]", "[pack] starts='1 positions'"),
    "pack-starts-outside": ("[pack]\ncount = 1\nstarts = [[-5.0, 10.0]]", "[pack] starts[0] = [-5, 10]"),
    "pack-starts-overlap": ("[pack]\ncount = 2\nstarts = [[10.0, 10.0], [11.0, 10.0]]", "robots overlap"),
    "pack-starts-split": ("[pack]\ncount = 2\nstarts = [[10.0, 10.0], [70.0, 70.0]]", "not connected"),
    "pack-starts-string": ("[pack]\ncount = 1\nstarts = 'here'", "[pack] starts = 'here'"),
    "sensing-range-zero": ("[sensing]\nrange = 0", "[sensing] range=0"),
    "sensing-range-diagonal": ("[sensing]\nrange = 500", "[sensing] range = 500: expected at most the map diagonal"),
    "sensing-range-huge": ("[sensing]\nrange = 1e9", "[sensing] range=1000000000"),
    "sensing-range-nan": ("[sensing]\nrange = nan", "[sensing] range = nan"),
    "sensing-rays-few": ("[sensing]\nrays = 3", "[sensing] rays=3"),
    "sensing-rays-many": ("[sensing]\nrays = 1000000000", "[sensing] rays=1000000000"),
    "sensing-every-zero": ("[sensing]\nevery = 0", "[sensing] every=0"),
    "comm-range-zero": ("[comm]\nrange = 0", "[comm] range=0"),
    "comm-range-inf": ("[comm]\nrange = inf", "[comm] range = inf"),
    "comm-range-string": ("[comm]\nrange = '35'", "[comm] range = '35': expected a finite number"),
    "comm-range-huge": ("[comm]\nrange = 1e308", "[comm] range=1e+308"),
    "comm-unknown-key": ("[comm]\nrnage = 30", "unknown key 'rnage'; did you mean 'range'"),
    "comm-model-unknown": ("[comm]\nmodel = 'radio'", "[comm] model='radio': one of disc, line-of-sight"),
    "comm-monitor-model-unknown": ("[comm]\nmonitor_model = 'los'", "[comm] monitor_model='los': one of disc"),
    "comm-exponent": ("[comm]\nexponent = 0", "[comm] exponent=0: a number in (0, 10]"),
    "comm-wall-loss": ("[comm]\nwall_loss_db = -1", "[comm] wall_loss_db=-1: dB in [0, 200]"),
    "comm-thickness-loss": ("[comm]\nthickness_loss_db = 500", "[comm] thickness_loss_db=500: dB in [0, 200]"),
    "comm-threshold": ("[comm]\nthreshold_db = 3", "[comm] threshold_db=3: dB in [-60, 0]"),
    "comm-threshold-string": ("[comm]\nthreshold_db = 'low'", "[comm] threshold_db = 'low': expected a finite number"),
    "comm-model-number": ("[comm]\nmodel = 3", "[comm] model = 3: expected a string"),
    "comm-exponent-overflow": ("[comm]\nmodel = 'path-loss'\nexponent = 0.001\nthreshold_db = -60",
                               "[comm] exponent=0.001: with threshold_db = -60 and range = 35, a number >= 1.35"),
    "planner-angles": ("[planner]\nangles = 2", "[planner] angles=2"),
    "planner-margin": ("[planner]\nmargin = 1", "[planner] margin=1"),
    "planner-transit": ("[planner]\ntransit_margin = 0.5", "[planner] transit_margin=0.5"),
    "planner-clearance": ("[planner]\nclearance = -1", "[planner] clearance=-1"),
    "planner-gain": ("[planner]\ngain_threshold = 2", "[planner] gain_threshold=2"),
    "planner-stall": ("[planner]\nstall_iterations = 0", "[planner] stall_iterations=0"),
    "planner-rewind": ("[planner]\nrewind_after = -1", "[planner] rewind_after=-1"),
    "planner-outline": ("[planner]\noutline = 'geos'", "[planner] outline='geos': one of union, traced"),
    "planner-tether": ("[planner]\ntether_guard = 1", "[planner] tether_guard = 1: expected true or false"),
    "planner-exact": ("[planner]\nexact_spacing = 1", "[planner] exact_spacing = 1: expected true or false"),
    "planner-step-nan": ("[planner]\nstep_radius = nan", "[planner] step_radius = nan"),
    "planner-step-huge": ("[planner]\nstep_radius = 1e300", "[planner] step_radius = 1e+300: expected a number in (0"),
    "planner-hop-huge": ("[planner]\nhop_scale = 1e300", "[planner] hop_scale = 1e+300: the hop hop_scale * step"),
    "trajopt-method": ("[trajopt]\nmethod = 'magic'", "[trajopt] TrajOptConfig.method: 'magic'"),
    "trajopt-intervals": ("[trajopt]\nintervals_per_segment = 0", "[trajopt] TrajOptConfig.intervals_per_segment"),
    "trajopt-intervals-huge": ("[trajopt]\nintervals_per_segment = 100000", "[trajopt] TrajOptConfig.intervals"),
    "trajopt-check-step": ("[trajopt]\ncheck_step = 0", "[trajopt] TrajOptConfig.check_step: 0.0"),
    "trajopt-tolerance": ("[trajopt]\ntolerance = -1", "[trajopt] TrajOptConfig.tolerance: -1.0"),
    "run-target-zero": ("[run]\ncoverage_target = 0", "[run] coverage_target=0"),
    "run-target-big": ("[run]\ncoverage_target = 1.5", "[run] coverage_target=1.5"),
    "run-iterations-zero": ("[run]\nmax_iterations = 0", "[run] max_iterations=0"),
    "run-iterations-huge": ("[run]\nmax_iterations = 1000000000000", "[run] max_iterations=1000000000000"),
    "run-planner": ("[run]\nplanner = 'teleport'", "[run] planner = 'teleport': expected one of"),
    "run-seed-negative": ("[run]\nseed = -1", "[run] seed=-1: an integer >= 0"),
    "run-dt-one": ("[run]\nphysics_dt = 1.0", "[run] physics_dt = 1: a robot would move"),
    "run-dt-zero": ("[run]\nphysics_dt = 0", "[run] physics_dt=0"),
    "run-dt-inf": ("[run]\nphysics_dt = inf", "[run] physics_dt = inf"),
    "run-substeps": ("[run]\nphysics_substeps = 0", "[run] physics_substeps=0"),
    "run-substeps-huge": ("[run]\nphysics_substeps = 100000", "[run] physics_substeps=100000"),
    "run-deviation": ("[run]\ndeviation_limit = 15", "[run] deviation_limit = 15: a halt could break a link"),
    "run-deviation-nan": ("[run]\ndeviation_limit = nan", "[run] deviation_limit = nan"),
    "expect-coverage": ("[expect]\ncoverage = 2", "[expect] coverage=2"),
    "expect-iteration": ("[expect]\nby_iteration = 0", "[expect] by_iteration=0"),
    "expect-violations": ("[expect]\nmax_violations = -1", "[expect] max_violations=-1"),
    "events-no-kind": ("[[events]]\nat = 1.0", "[[events]][0]: missing key 'kind'"),
    "events-all-fail": ("[pack]\ncount = 1\n[[events]]\nkind = 'robot_failure'\nrobot = 0\nat = 0.0",
                        "[[events]][0] robot = 0: every robot would have failed"),
    "events-range-small": ("[[events]]\nkind = 'comm_range'\nrange = 0.5\nat = 0.0", "[[events]][0] range = 0.5"),
    "base-no-route": ("[base]\nspeed = 2.0", "[base] route=[]: expected at least one [x, y] waypoint"),
    "unknown-table": ("[pakc]\ncount = 3", "unknown key 'pakc'; did you mean 'pack'"),
    "table-not-table": ("comm = 3", "[comm]: expected a table"),
}
for _name, (_extra, _needle) in SCENARIO_KEYS.items():
    for _command in ("check", "run"):
        _argv = ("check", "s.toml") if _command == "check" else ("run", "s.toml", "--no-record", "--quiet")
        case(f"{_command}-{_name}", _argv, _needle, s__toml=_scenario(_extra))

# ---- scenario files ----
case("scenario-missing", "check nothing.toml", "scenario 'nothing.toml': no such file")
case("scenario-unknown-name", "check paper-spars", "no such file or named scenario")
case("scenario-directory", "check sub.toml", "scenario 'sub.toml'", sub__toml__keep="")
case("scenario-device", "check /dev/null", "scenario '/dev/null': not a regular file")
case("scenario-bad-toml", "check s.toml", "s.toml: not valid TOML", s__toml="[map\nwidth = 3")
case("scenario-not-utf8", "check s.toml", "s.toml: cannot be read", s__toml=b"name = \"\xff\xfe\"\n")
case("scenario-binary", "check s.toml", "s.toml", s__toml=os.urandom(64).replace(b"\n", b" "))
case("scenario-name-number", "check s.toml", "name = 5", s__toml="name = 5\n")
case("scenario-name-empty", "check s.toml", "name = ''", s__toml="name = ''\n")
case("scenario-name-control", "check s.toml", "name = 'a\\nb'", s__toml='name = "a\\nb"\n')
case("run-scenario-missing", "run nothing.toml --no-record", "scenario 'nothing.toml': no such file")

# ---- run flags ----
for _flag, _value, _needle in [
    ("--robots", "0", "--robots 0: expected an integer >= 1"),
    ("--robots", "-1", "--robots -1"),
    ("--robots", "abc", "--robots 'abc'"),
    ("--robots", "2.5", "--robots '2.5'"),
    ("--robots", "1180591620717411303424", "--robots 1180591620717411303424"),
    ("--robots", "300", "[pack] count=300: an integer from 1 to 256"),
    ("--rc", "0", "--rc 0: expected a finite number > 0"),
    ("--rc", "-1", "--rc -1"),
    ("--rc", "nan", "--rc nan"),
    ("--rc", "inf", "--rc inf"),
    ("--rc", "1e308", "[comm] range=1e+308"),
    ("--rc", "abc", "--rc 'abc'"),
    ("--rs", "0", "--rs 0"),
    ("--rs", "nan", "--rs nan"),
    ("--rs", "inf", "--rs inf"),
    ("--rs", "1e9", "[sensing] range=1000000000"),
    ("--rs", "2000", "[sensing] range = 2000: expected at most the map diagonal 113"),
    ("--seed", "-1", "--seed -1"),
    ("--seed", "abc", "--seed 'abc'"),
    ("--seed", "1.5", "--seed '1.5'"),
    ("--seed", "99999999999999999999999", "--seed 99999999999999999999999"),
    ("--planner", "foo", "--planner foo: [run] planner = 'foo': expected one of"),
    ("--planner", "", "[run] planner = ''"),
    ("--map", "missing.yaml", "[map] path ="),
    ("--map", "map.txt", "[map] path="),
    ("--out", "out_dir", "--out 'out_dir': is a directory"),
    ("--out", "/proc/x.rrd", "--out '/proc/x.rrd': cannot write in '/proc'"),
    ("--out", "/dev/full", "--out '/dev/full'"),
    ("--out", "run.txt", "--out 'run.txt': expected a file name ending in .rrd"),
    ("--out", "s.toml", "--out 's.toml'"),
    ("--summary", "out_dir", "--summary 'out_dir': is a directory"),
    ("--summary", "/proc/x.json", "--summary '/proc/x.json': cannot write"),
    ("--summary", "summary.txt", "--summary 'summary.txt': expected a file name ending in .json"),
    ("--summary", "/dev/null", "--summary '/dev/null'"),
]:
    case(f"run{_flag}={_value or 'empty'}", ("run", "s.toml", _flag, _value, "--quiet"), _needle, s__toml=TINY,
         out_dir__keep="")  # fmt: skip
case("run-unknown-flag", "run s.toml --robts 3", "unrecognized arguments: --robts 3", s__toml=TINY)
case("run-missing-value", "run s.toml --rc", "argument --rc: expected one argument", s__toml=TINY)
case("run-summary-is-map", "run h.toml --summary plan.json --no-record", "--summary 'plan.json': is an input",
     h__toml='name = "h"\n[map]\npath = "plan.json"\n',
     plan__json='{"verts": [[0, 0], [6, 0], [6, 6], [0, 6]], "bbox": {"min": [0, 0], "max": [6, 6]}}')  # fmt: skip
case("run-out-and-no-record", "run s.toml --out r.rrd --no-record", "--out 'r.rrd' and --no-record", s__toml=TINY)
case("run-logs-is-a-file", "run s.toml --quiet", "cannot write in 'logs'", s__toml=TINY, logs="not a folder")
case("run-seed-hex", "run s.toml --seed 0x10", "--seed '0x10'", s__toml=TINY)
case("run-count-beyond-int64", "check s.toml", "[pack] count = 99999999999999999999: expected an integer",
     s__toml=_scenario("[pack]\ncount = 99999999999999999999"))  # fmt: skip
case("run-name-too-long", "check s.toml", "expected a non-empty printable string of at most 200",
     s__toml=_scenario(f"name = '{'x' * 201}'"))  # fmt: skip
case("sweep-planners-empty", "sweep --maps s.toml --planners ,, --out r.csv", "--planners ',,'", s__toml=TINY)
case("figures-out-holds-input", "figures figs/table.md --out figs", "figs/table.md", figs__keep="")
case("run-out-locked", "run s.toml --out locked.rrd --quiet", "another packexplore process", s__toml=TINY)
case("no-command", (), "the following arguments are required: command")
case("unknown-command", "fly", "invalid choice: 'fly'")

# ---- map command ----
case("map-out-dir", "map s.toml --out out_dir", "--out 'out_dir': is a directory", s__toml=TINY, out_dir__keep="")
case("map-out-suffix", "map s.toml --out map.jpg", "--out 'map.jpg': expected a file name ending in .png",
     s__toml=TINY)  # fmt: skip
case("map-out-proc", "map s.toml --out /proc/m.png", "--out '/proc/m.png': cannot write", s__toml=TINY)
case("map-out-is-input", "map i.toml --out m.png", "--out 'm.png': is an input",
     i__toml='name = "i"\n[map]\npath = "m.png"\n', m__png=PGM)  # fmt: skip
case("map-bad-scenario", "map s.toml", "[pack] count=0", s__toml=_scenario("[pack]\ncount = 0"))

# ---- map files (through a scenario) ----
_YAML = "image: m.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\n"
for _name, _yaml, _needle in [
    ("origin-two", "image: m.pgm\nresolution: 0.05\norigin: [0.0, 0.0]\n", "origin = [0.0, 0.0]: expected [x, y, yaw]"),
    ("resolution-word", "image: m.pgm\nresolution: fine\n", "resolution = 'fine': expected a number"),
    ("resolution-zero", "image: m.pgm\nresolution: 0\n", "resolution = 0"),
    ("resolution-nan", "image: m.pgm\nresolution: .nan\n", "resolution = nan"),
    ("image-missing", "image: none.pgm\nresolution: 0.05\n", "image = 'none.pgm': no such file"),
    ("unknown-key", _YAML + "modee: trinary\n", "unknown key 'modee'; did you mean 'mode'"),
    ("not-mapping", "- 1\n- 2\n", "expected a mapping"),
    ("bad-yaml", "image: [m.pgm\n", "not valid YAML"),
    ("thresholds", _YAML + "free_thresh: 0.9\n", "free_thresh = 0.9: must be below occupied_thresh"),
]:
    case(f"rosmap-{_name}", "check r.toml", _needle, r__toml='name = "r"\n[map]\npath = "r.yaml"\n', r__yaml=_yaml,
         m__pgm=PGM)  # fmt: skip
case("imagemap-garbage", "check p.toml", "p.png", p__toml='name = "p"\n[map]\npath = "p.png"\n',
     p__png=b"\x89PNG\r\n\x1a\n" + b"\0" * 40)  # fmt: skip
case("houseexpo-garbage", "check j.toml", "j.json", j__toml='name = "j"\n[map]\npath = "j.json"\n', j__json="{nope")

# ---- recordings ----
case("picture-missing", "picture none.rrd", "recording 'none.rrd': no such file")
case("picture-directory", "picture out_dir", "recording 'out_dir': not a regular file", out_dir__keep="")
case("picture-empty", "picture r.rrd", "recording 'r.rrd': not a readable packexplore recording", r__rrd=b"")
case("picture-random", "picture r.rrd", "recording 'r.rrd': not a readable", r__rrd=os.urandom(4096))
case("picture-text", "picture r.rrd", "recording 'r.rrd': not a readable", r__rrd="hello\n" * 50)
case("picture-truncated", "picture cut.rrd", "recording 'cut.rrd': not a readable")
case("picture-corrupt-middle", "picture mangled.rrd", "recording 'mangled.rrd'")
case("picture-out-dir", "picture good.rrd --out out_dir", "--out 'out_dir': is a directory", out_dir__keep="")
case("picture-out-suffix", "picture good.rrd --out good.rrd", "--out 'good.rrd': expected a file name ending in .png")
case("picture-out-proc", "picture good.rrd --out /proc/p.png", "--out '/proc/p.png': cannot write")

# ---- results files (figures) ----
_HEADER = None  # filled in by the fixture: the current header line


def _table(*lines: str) -> str:
    return "\n".join(["{HEADER}", *lines]) + "\n"


case("figures-missing", "figures none.csv --out figs", "none.csv: no such results file")
case("figures-empty-csv", "figures r.csv --out figs", "r.csv: no rows", r__csv="")
case("figures-header-only", "figures r.csv --out figs", "r.csv: no rows", r__csv=_table())
case("figures-xlsx", "figures r.xlsx --out figs", "r.xlsx: expected a results table ending in .csv or .parquet",
     r__xlsx=b"x")  # fmt: skip
case("figures-random-bytes", "figures r.csv --out figs", "r.csv: not a UTF-8 CSV", r__csv=b"\xff\xfe" + os.urandom(200))
case("figures-latin1", "figures r.csv --out figs", "r.csv: not a UTF-8 CSV", r__csv="key,caf\xe9\n".encode("latin-1"))
case("figures-nul", "figures r.csv --out figs", "r.csv: line", r__csv=_table("{ROW}", "a\0b,c"))
case("figures-other-layout", "figures r.csv --out figs", "r.csv: not a sweep table", r__csv="a,b\n1,2\n")
case("figures-short-middle-row", "figures r.csv --out figs", "r.csv: line 3:", r__csv=_table("{ROW}", "x,y", "{ROW2}"))
case("figures-non-integer", "figures r.csv --out figs", "r.csv: line 2: robots = 'many': expected an integer",
     r__csv=_table("{ROW_BAD_INT}"))  # fmt: skip
case("figures-non-number", "figures r.csv --out figs", "r.csv: line 2: rc = 'wide': expected a number",
     r__csv=_table("{ROW_BAD_FLOAT}"))  # fmt: skip
case("figures-duplicate-key", "figures r.csv --out figs", "r.csv: line 3: key", r__csv=_table("{ROW}", "{ROW}"))
case("figures-bad-status", "figures r.csv --out figs", "r.csv: line 2: status = 'maybe'",
     r__csv=_table("{ROW_BAD_STATUS}"))  # fmt: skip
case("figures-trace-not-json", "figures r.csv --out figs", "r.csv: line 2: coverage_trace = 'up'",
     r__csv=_table("{ROW_BAD_TRACE}"))  # fmt: skip
case("figures-ok-row-without-iterations", "figures r.csv --out figs", "r.csv: line 2: iterations is empty",
     r__csv=_table("{ROW_NO_ITERATIONS}"))  # fmt: skip
case("figures-row-without-rc", "figures r.csv --out figs", "r.csv: line 2: rc is empty", r__csv=_table("{ROW_NO_RC}"))
case("figures-empty-parquet", "figures r.parquet --out figs", "r.parquet: not a readable Parquet", r__parquet=b"")
case("figures-random-parquet", "figures r.parquet --out figs", "r.parquet: not a readable Parquet",
     r__parquet=b"PAR1" + os.urandom(300) + b"PAR1")  # fmt: skip
case("figures-directory", "figures out_dir --out figs", "out_dir", out_dir__keep="")
case("figures-out-file", "figures good.csv --out taken.txt", "--out 'taken.txt': not a directory", taken__txt="x")
case("figures-out-proc", "figures good.csv --out /proc/figs", "--out '/proc/figs", code=2)

# ---- sweep grids ----
_SWEEP = ("sweep", "--maps", "s.toml", "--planners", "pack", "--robots", "2", "--seeds", "0", "--executor", "serial",
          "--quiet", "--out", "r.csv")  # fmt: skip
for _name, _extra, _needle in [
    ("unknown-planner", ("--planners", "teleport"), "[run] planner = 'teleport'"),
    ("unknown-map", ("--maps", "nowhere"), "scenario 'nowhere': no such file or named scenario"),
    ("bad-map-key", ("--maps", "bad.toml"), "bad.toml: [pack] radius=0"),
    ("seed-negative", ("--seeds", "-1"), "--seeds"),
    ("seeds-huge-range", ("--seeds", "0-100000000"), "--seeds '0-100000000': the range"),
    ("seeds-word", ("--seeds", "a-b"), "--seeds 'a-b'"),
    ("rc-zero", ("--rc", "0"), "--rc: rc = (0.0,)"),
    ("rc-nan", ("--rc", "nan"), "--rc: rc = (nan,)"),
    ("rc-inf", ("--rc", "inf"), "--rc: rc = (inf,)"),
    ("rc-word", ("--rc", "far"), "--rc 'far'"),
    ("robots-zero", ("--robots", "0"), "--robots: robots = (0,)"),
    ("robots-huge", ("--robots", "100000"), "--robots: robots = (100000,)"),
    ("robots-empty", ("--robots", ","), "--robots ',': expected at least one value"),
    ("robots-empty-string", ("--robots", ""), "--robots '': expected at least one value"),
    ("comm-models-empty-string", ("--comm-models", ""), "--comm-models '': expected at least one value"),
    ("comm-models-unknown", ("--comm-models", "disc,radio"), "--comm-models: comm_models = ('disc', 'radio')"),
    ("base-speeds-empty-string", ("--base-speeds", ""), "--base-speeds '': expected at least one value"),
    ("base-speeds-negative", ("--base-speeds", "-1"), "--base-speeds: base_speeds = (-1.0,)"),
    ("base-speeds-word", ("--base-speeds", "fast"), "--base-speeds 'fast'"),
    ("base-speeds-without-base", ("--base-speeds", "2"), "base_speeds needs a scenario with a [base] route"),
    ("wall-negative", ("--wall-limit", "-1"), "--wall-limit: wall_limit = -1.0"),
    ("wall-nan", ("--wall-limit", "nan"), "--wall-limit: wall_limit = nan"),
    ("wall-word", ("--wall-limit", "long"), "--wall-limit 'long'"),
    ("iterations-zero", ("--max-iterations", "0"), "--max-iterations 0"),
    ("iterations-word", ("--max-iterations", "x"), "--max-iterations 'x'"),
    ("iterations-huge", ("--max-iterations", "10000000000000"), "--max-iterations 10000000000000"),
    ("target-zero", ("--coverage-target", "0"), "--coverage-target: coverage_target = 0.0"),
    ("target-nan", ("--coverage-target", "nan"), "--coverage-target: coverage_target = nan"),
    ("target-big", ("--coverage-target", "2"), "--coverage-target: coverage_target = 2.0"),
    ("workers-zero", ("--workers", "0"), "--workers 0"),
    ("workers-many", ("--workers", "100000"), "--workers 100000"),
    ("grid-too-big", ("--seeds", "0-9999", "--robots", "1-200", "--rc", "30,35"), "runs in the grid; at most"),
    ("executor", ("--executor", "cloud"), "invalid choice: 'cloud'"),
    ("out-suffix", ("--out", "r.txt"), "--out 'r.txt': expected a file name ending in .csv or .parquet"),
    ("out-dir", ("--out", "out_dir"), "--out 'out_dir': is a directory"),
    ("out-proc", ("--out", "/proc/r.csv"), "--out '/proc/r.csv': cannot write"),
    ("out-locked", ("--out", "locked.csv"), "another packexplore process"),
    ("resume-short-row", ("--out", "short.csv"), "short.csv: line 3:"),
    ("resume-non-integer", ("--out", "badint.csv"), "badint.csv: line 2: robots = 'many'"),
    ("resume-other-parameters", ("--out", "done.csv", "--coverage-target", "0.5"),
     "done.csv: 1 of its rows were run with other parameters"),
]:  # fmt: skip
    case(f"sweep-{_name}", _SWEEP + _extra, _needle, s__toml=TINY, bad__toml=_scenario("[pack]\nradius = 0"),
         out_dir__keep="", short__csv=_table("{ROW}", "x,y", "{ROW2}"), badint__csv=_table("{ROW_BAD_INT}"),
         done__csv=_table("{ROW_DONE}"))  # fmt: skip
for _name, _grid, _needle in [
    ("grid-unknown-planner-limit", "max_iterations = {pakc = 3}",
     "max_iterations: unknown planner 'pakc'; did you mean 'pack'"),
    ("grid-seeds-negative", "seeds = [-1]", "g.toml: seeds = [-1]: expected seeds from 0 to"),
    ("grid-rc-nan", "rc = [nan]", "g.toml: rc = [nan]"),
    ("grid-rc-string", 'rc = ["35"]', "g.toml: rc = ['35']"),
    ("grid-robots-zero", "robots = [0]", "g.toml: robots = [0]"),
    ("grid-maps-empty", "maps = []", "g.toml: maps = []"),
    ("grid-comm-models-empty", "comm_models = []", "comm_models = []: expected a list of comm models (at least one)"),
    ("grid-base-speeds-nan", "base_speeds = [nan]", "g.toml: base_speeds = [nan]"),
    ("grid-unknown-key", "robot = [2]", "unknown key 'robot'; did you mean 'robots'"),
    ("grid-wall-negative", "wall_limit = -1", "g.toml: wall_limit = -1"),
    ("grid-target-inf", "coverage_target = inf", "g.toml: coverage_target = inf"),
    ("grid-bad-toml", "planners = [", "g.toml: not valid TOML"),
    ("grid-missing-map", 'maps = ["gone.toml"]', "scenario 'gone.toml': no such file"),
    ("grid-unknown-planner", 'planners = ["pakc"]', "[run] planner = 'pakc'"),
]:  # fmt: skip
    case(f"sweep-{_name}", ("sweep", "g.toml", "--executor", "serial", "--quiet", "--out", "r.csv"), _needle,
         g__toml=_grid + '\nmaps = ["s.toml"]\n' if not _grid.startswith("maps") and "gone" not in _grid else _grid,
         s__toml=TINY)  # fmt: skip
case("sweep-grid-missing", "sweep none.toml --out r.csv", "none.toml: cannot be read")
case("sweep-grid-and-preset", "sweep g.toml --preset paper-quick --out r.csv", "give a grid file or --preset, not both",
     g__toml="")  # fmt: skip
case("sweep-no-out", "sweep --maps s.toml", "--out RESULTS.csv is required", s__toml=TINY)
case("sweep-unknown-preset", "sweep --preset paper-slow", "invalid choice: 'paper-slow'")

# ---- what the eleventh session's fuzzing found: nesting, integers beyond float, odd files and names ----
DEEP = "[" * 5000 + "]" * 5000  # every parser here recurses: RecursionError, not its own error class
BIG = "1" + "0" * 400  # TOML, YAML and JSON integers have no bound; float() of this overflows
_DIGITS = "9" * 5000  # beyond Python's 4300-digit limit for int(): a ValueError inside the parser
_R_TOML = 'name = "r"\n[map]\npath = "r.yaml"\n'
_J_TOML = 'name = "j"\n[map]\npath = "j.json"\n'
_PLAN = '{"verts": [[0, 0], [6, 0], [6, 6], [0, 6]]'
for _name, _argv, _needle, _files in [
    ("scenario-nested", "check s.toml", "s.toml: not valid TOML (nested too deeply)", {"s.toml": f"a = {DEEP}\n"}),
    ("run-scenario-nested", "run s.toml --no-record", "not valid TOML (nested too deeply)",
     {"s.toml": f"a = {{b = {DEEP}}}\n"}),
    ("scenario-digits", "check s.toml", "s.toml: not valid TOML (Exceeds the limit (4300 digits)",
     {"s.toml": f"a = {_DIGITS}\n"}),
    ("scenario-int-beyond-float", "check s.toml", "[comm] range = 1000000000",
     {"s.toml": _scenario(f"[comm]\nrange = {BIG}")}),
    ("scenario-name-too-long-for-the-disk", ("check", "x" * 300 + ".toml"), "cannot be read (File name too long)", {}),
    ("grid-nested", "sweep g.toml --out r.csv", "g.toml: not valid TOML (nested too deeply)",
     {"g.toml": f"maps = {DEEP}\n"}),
    ("grid-int-beyond-float", "sweep g.toml --out r.csv", "g.toml: rc = [1000000",
     {"g.toml": f"maps = ['s.toml']\nrc = [{BIG}]\n"}),
    ("grid-wall-beyond-float", "sweep g.toml --out r.csv", "g.toml: wall_limit = 1000000",
     {"g.toml": f"maps = ['s.toml']\nwall_limit = {BIG}\n"}),
    ("grid-directory", "sweep out_dir --out r.csv", "out_dir: not a regular file", {}),
    ("rosmap-nested", "check r.toml", "r.yaml: not valid YAML (nested too deeply)", {"r.yaml": DEEP}),
    ("rosmap-digits", "check r.toml", "r.yaml: not valid YAML (Exceeds the limit",
     {"r.yaml": f"resolution: {_DIGITS}\n"}),
    ("rosmap-resolution-beyond-float", "check r.toml", "resolution = 1000000000",
     {"r.yaml": f"image: m.pgm\nresolution: {BIG}\n"}),
    ("rosmap-origin-element", "check r.toml", "origin[1] = nan: expected a finite number",
     {"r.yaml": "image: m.pgm\nresolution: 1.0\norigin: [0, .nan, 0]\n"}),
    ("rosmap-image-directory", "check r.toml", "image = 'out_dir': not a regular file",
     {"r.yaml": "image: out_dir\nresolution: 1.0\n"}),
    ("map-path-directory", "check d.toml", "[map] path = 'd.yaml': not a regular file",
     {"d.toml": 'name = "d"\n[map]\npath = "d.yaml"\n', "d.yaml.keep": ""}),
    ("houseexpo-nested", "check j.toml", "j.json: not valid JSON (nested too deeply)", {"j.json": DEEP}),
    ("houseexpo-digits", "check j.toml", "j.json: not valid JSON (Exceeds the limit", {"j.json": f"[{_DIGITS}]"}),
    ("houseexpo-vertex-beyond-float", "check j.toml", "verts[1] = [1000000",
     {"j.json": f'{{"verts": [[0, 0], [{BIG}, 0], [1, 1]]}}'}),
    ("houseexpo-span-overflows", "check j.toml", "j.json at pixels_per_metre = 20: size inf",
     {"j.json": '{"verts": [[-1.7e308, 0], [1.7e308, 0], [1.7e308, 1], [-1.7e308, 1]]}'}),
    ("houseexpo-bbox-beyond-float", "check j.toml", "bbox.max = [1000000",
     {"j.json": f'{_PLAN}, "bbox": {{"min": [0, 0], "max": [{BIG}, 6]}}}}'}),
    ("map-out-is-ros-image", "map r.toml --out m.png", "--out 'm.png': is an input",
     {"r.yaml": "image: m.png\nresolution: 1.0\n"}),
    ("run-summary-is-ros-image", "run r.toml --no-record --summary m.json", "--summary 'm.json': is an input",
     {"r.yaml": "image: m.json\nresolution: 1.0\n"}),
    ("run-summary-name-too-long", ("run", "s.toml", "--no-record", "--summary", "x" * 300 + ".json"),
     "cannot be written (File name too long)",
     {}),
    ("run-out-name-too-long", ("run", "s.toml", "--out", "x" * 300 + ".rrd"), "cannot be written (File name too long)",
     {}),
    ("run-out-partial-is-directory", "run s.toml --out x.rrd", "its partial file 'x.partial.rrd': is a directory",
     {"x.partial.rrd.keep": ""}),
    ("run-out-lock-is-directory", "run s.toml --out x.rrd", "--out 'x.rrd': cannot be locked (.x.rrd.lock",
     {".x.rrd.lock.keep": ""}),
    ("figures-trace-nested", "figures r.csv --out figs", "r.csv: line 2: coverage_trace",
     {"r.csv": _table("{ROW_DEEP_TRACE}")}),
    ("figures-trace-beyond-float", "figures r.csv --out figs", "r.csv: line 2: coverage_trace",
     {"r.csv": _table("{ROW_BIG_TRACE}")}),
    ("figures-int-beyond-int64", "figures r.csv --out figs", "r.csv: line 2: robots = '1000",
     {"r.csv": _table("{ROW_BIG_INT}")}),
    ("sweep-figures-without-preset", "sweep --maps s.toml --out r.csv --figures figs",
     "--figures figs: only takes effect with --preset",
     {}),
    ("sweep-format-without-preset", "sweep --maps s.toml --out r.csv --format pdf",
     "--format pdf: only takes effect with --preset",
     {}),
    ("sweep-address-without-ray", "sweep --maps s.toml --out r.csv --address x:1",
     "--address 'x:1': only takes effect with --executor ray",
     {}),
]:  # fmt: skip
    _files = {"s.toml": TINY, "r.toml": _R_TOML, "j.toml": _J_TOML, "m.pgm": PGM, "m.png": PGM, "m.json": PGM,
              "out_dir.keep": "", **_files}  # fmt: skip
    case(f"found-{_name}", _argv, _needle, **{key.replace(".", "__"): value for key, value in _files.items()})
