# Shared by the command-line tests (sourced): one "ok"/"FAIL" line per check, failures counted.
failures=0
check() {  # check NAME CONDITION...
  local name=$1
  shift
  if "$@"; then echo "ok   $name"; else echo "FAIL $name"; failures=$((failures + 1)); fi
}
status_is() { [ "$1" -eq "$2" ]; }
contains() { grep -q -- "$2" "$1"; }
