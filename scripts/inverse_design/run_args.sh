# Command line shared by the *_run.sh / run_all.sh drivers (sourced, not run).
#
#   parse_run_args HELP_LINES "$@"
#
# Takes --quick, --out DIR, --bin MORPHGEN, --threads N and -h (prints the caller's
# header lines HELP_LINES, e.g. 2,19). A caller with options of its own defines
# `own_option NAME VALUE`, which stores VALUE and returns 0 for its options (each takes
# one value) and 1 otherwise. Sets quick, out, bin (--bin, else $MORPHGEN, else
# $root/target/release/morphgen), threads (kept when not given), py ($MORPHGEN_PYTHON or
# python3; the examples run as modules of the package inverse_design, so scripts/ goes on
# PYTHONPATH), and stops with exit 2 on an unknown argument or a missing binary.
parse_run_args() {
  local help_lines=$1
  shift
  quick=0
  out=""
  bin="${MORPHGEN:-$root/target/release/morphgen}"
  while [ $# -gt 0 ]; do
    case "$1" in
      --quick) quick=1 ;;
      --out) out="$2"; shift ;;
      --bin) bin="$2"; shift ;;
      --threads) threads="$2"; shift ;;
      -h|--help) sed -n "${help_lines}p" "$0"; exit 0 ;;
      *)
        if declare -F own_option >/dev/null && own_option "$1" "${2-}"; then
          shift
        else
          echo "unknown argument: $1" >&2
          exit 2
        fi
        ;;
    esac
    shift
  done
  py="${MORPHGEN_PYTHON:-python3}"
  export PYTHONDONTWRITEBYTECODE=1  # no __pycache__ in the source tree
  export PYTHONPATH="$root/scripts${PYTHONPATH:+:$PYTHONPATH}"
  [ -x "$bin" ] || { echo "morphgen binary not found: $bin (build with cargo build --release, or --bin)" >&2; exit 2; }
}
