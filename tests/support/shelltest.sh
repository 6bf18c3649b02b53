# What shell tests share; source it after making $tmp:
#   . "$(dirname "$0")/../support/shelltest.sh"
# ok TEXT / bad TEXT: one result line (bad also shows $tmp/err and counts in
# $failed);
# sim_scene BUILD_DIR OUT_DIR W H || exit 1:
# makes OUT_DIR/cal.txt (calibrated from a simulated point-source stack) and
# OUT_DIR/scene/coded.pgm (a W×H coded scene), with the simulator's fast
# two-lobe PSF when it has one (the tests are about formats, not optics).
# On failure it prints the tools' output and "FAIL: ..." and returns 1.
failed=0
ok() { echo "ok   $1"; }
bad() {
    echo "FAIL $1"
    [ -f "$tmp/err" ] && sed 's/^/     | /' "$tmp/err" | head -20
    failed=$((failed + 1))
}

sim_scene() {
    _bd=$1
    _out=$2
    _psf=
    if "$_bd/dhpsf-sim" --help 2>&1 | grep -q twolobe; then _psf="--psf twolobe"; fi
    # shellcheck disable=SC2086
    "$_bd/dhpsf-sim" stack --out "$_out/stack" $_psf >"$_out/sim.log" 2>&1 &&
        "$_bd/dhpsf-calib" --stack "$_out/stack/stack.csv" --out "$_out/cal.txt" >>"$_out/sim.log" 2>&1 &&
        "$_bd/dhpsf-sim" scene --out "$_out/scene" --size "${3}x$4" $_psf >>"$_out/sim.log" 2>&1 || {
        cat "$_out/sim.log"
        echo "FAIL: could not simulate the scene"
        return 1
    }
}
