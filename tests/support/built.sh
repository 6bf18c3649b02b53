# What a shell test needs before it starts; source it first:
#   . "$(dirname "$0")/../support/built.sh"
#   need_built "$B" dhpsf dhpsf-stream tests/fakev4l2.so || exit 77
# need_built BUILD_DIR NAME...: 0 when every BUILD_DIR/NAME exists, else one
# SKIP line naming what is missing and how to build it, and 1.
# abs PATH: PATH made absolute, symbolic links resolved.
need_built() {
    _b=$1
    shift
    _missing=
    for _t in "$@"; do
        [ -e "$_b/$_t" ] || _missing="$_missing $_b/$_t"
    done
    [ -z "$_missing" ] && return 0
    echo "SKIP:$_missing not built (make tools, or make$_missing)"
    return 1
}
abs() { (cd "$(dirname "$1")" && echo "$(pwd -P)/$(basename "$1")"); }
