#!/bin/sh
# make eval: measured accuracy of depth and restoration on simulated scenes
# (docs/accuracy.md). The paper's optics (f 83 mm, F/8.4, 1.4 um, CGH designed
# for 920..1080 mm around a 1 m focus), photon level for SNR ~30, 8-bit frames.
#
#   B=build sh scripts/eval.sh            full table (~1 min)
#   EVAL_QUICK=1 sh scripts/eval.sh       smaller scenes, ours only (CI)
#
# Environment: B (build dir), OUT (default out/eval), EVAL_SCENES (space-
# separated subset of: steps slant flat periodic rgb bayer), EVAL_SETS (of:
# ours cog paper). Prints a markdown table on stdout; per-run key-value files
# in $OUT/<scene>/<set>.txt. Exit 1 only if a tool fails.
set -e

B=${B:-build}
OUT=${OUT:-out/eval}
SIM=$B/dhpsf-sim
CALIB=$B/dhpsf-calib
DHPSF=$B/dhpsf
QUICK=${EVAL_QUICK:-0}

fail() {
    echo "eval: $*" >&2
    exit 1
}

for t in "$SIM" "$CALIB" "$DHPSF"; do
    [ -x "$t" ] || fail "missing $t (build with: make B=$B tools)"
done

# Depth tiles: M = N = 128 every 32 px for every option set, so that the
# rows compare the estimators and filters, not the tiling. The scenes' depths
# span 950..1050 mm (100 mm); the calibration covers 940..1060 mm.
TILE=128
Q=4
Z0=940
Z1=1060
ZN=950
ZF=1050
CAL_STEP=${EVAL_CAL_STEP:-2}
if [ "$QUICK" = 1 ]; then
    SIZE=768x384
    SCENES=${EVAL_SCENES:-"steps flat"}
    SETS=${EVAL_SETS:-"ours"}
    BANDS=3
else
    SIZE=1024x512
    SCENES=${EVAL_SCENES:-"steps slant flat periodic rgb bayer"}
    SETS=${EVAL_SETS:-"ours cog paper"}
    BANDS=4
fi
# The paper's Wiener width sigma-hat = 18 is for M = 256; the same filter on
# a 128 tile (frequency indices scale with M) is 9.
PAPER_SIGMA=$((18 * TILE / 256))

mkdir -p "$OUT"

# step LABEL CMD...: runs CMD quietly (its output in $OUT/log), stops on failure.
step() {
    label=$1
    shift
    "$@" >>"$OUT/log" 2>&1 || {
        tail -5 "$OUT/log" >&2
        fail "$label failed: $*"
    }
}

: >"$OUT/log"
t0=$(date +%s)

# -- the element, once; the calibrations from its point-source stacks
step "CGH design" "$SIM" design --out "$OUT/cgh"
CGH=$OUT/cgh/cgh.pfm
step "grey stack" "$SIM" stack --out "$OUT/stack" --cgh "$CGH" --z0 $Z0 --z1 $Z1 --step "$CAL_STEP"
step "grey calibration" "$CALIB" --stack "$OUT/stack/stack.csv" --out "$OUT/cal.txt"
# Colour: one table per channel (ours) and green's alone (the paper's single
# table, also the fallback when the per-channel calibration is refused).
rgb_note=
case " $SCENES " in
*" rgb "* | *" bayer "*)
    step "RGB stacks" "$SIM" stack --out "$OUT/stack_rgb" --cgh "$CGH" --z0 $Z0 --z1 $Z1 --step "$CAL_STEP" --rgb
    step "green calibration" "$CALIB" --stack "$OUT/stack_rgb/G/stack.csv" --out "$OUT/cal_g.txt"
    if "$CALIB" --stack "$OUT/stack_rgb/channels.csv" --out "$OUT/cal_rgb.txt" >>"$OUT/log" 2>&1; then
        :
    else
        rgb_note=$(grep '^dhpsf-calib:' "$OUT/log" | tail -1)
        cp "$OUT/cal_g.txt" "$OUT/cal_rgb.txt"
    fi
    ;;
esac

has_bayer=0
if "$DHPSF" --help 2>/dev/null | grep -q -- '--bayer'; then
    has_bayer=1
fi

# scene NAME: simulate it into $OUT/NAME/scene
scene() {
    d=$OUT/$1/scene
    common="--cgh $CGH --size $SIZE --z-near $ZN --z-far $ZF --seed 7"
    case $1 in
    steps) step "scene steps" "$SIM" scene --out "$d" $common --texture leaves --shape steps --bands $BANDS ;;
    slant) step "scene slant" "$SIM" scene --out "$d" $common --texture leaves --shape slant ;;
    flat)
        # two wide depth bands, so that flat rectangles fit inside one depth
        step "scene flat" "$SIM" scene --out "$d" $common --texture leaves --shape steps --bands 2 --flat 4 \
            --flat-size 0.45
        ;;
    periodic)
        step "scene periodic" "$SIM" scene --out "$d" $common --texture periodic --period 24 --shape steps \
            --bands $BANDS
        ;;
    rgb) step "scene rgb" "$SIM" scene --out "$d" $common --texture leaves --shape steps --bands $BANDS --rgb ;;
    bayer)
        step "scene bayer" "$SIM" scene --out "$d" $common --texture leaves --shape steps --bands $BANDS \
            --bayer RGGB
        ;;
    *) fail "unknown scene '$1'" ;;
    esac
}

# options SET: the dhpsf option set
options() {
    case $1 in
    ours) echo "--tile $TILE --q $Q" ;;
    cog) echo "--tile $TILE --q $Q --peak cog" ;;
    paper) echo "--tile $TILE --q $Q --peak cog --wiener-sigma $PAPER_SIGMA --snr 33 --conf-min 1e-6" ;;
    *) fail "unknown option set '$1'" ;;
    esac
}

label_of() {
    case $1 in
    ours) echo "ours: Gaussian peak fit, confidence gate, calibrated Wiener width" ;;
    cog) echo "ours with the paper's CoG peak" ;;
    paper) echo "paper: CoG peak, sigma-hat 18 (M=256), SNR 33, no confidence gate" ;;
    esac
}

# value FILE KEY [DECIMALS]: the number after KEY in an evaluate report, or "-"
value() {
    awk -v k="$2" -v d="${3:-}" '$1 == k { v = $2 }
        END { if (v == "" || v == "nan") print "-"; else if (d == "") print v; else printf "%.*f\n", d, v }' "$1"
}

printf '| scene | options | tiles | valid %% | 1-depth tiles | of those valid %% | within 1 mm %% | within 2 mm %% | RMSE mm | worst mm | flat tiles valid %% | PSNR coded dB | PSNR restored dB | gain dB |\n'
printf '|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n'

for sc in $SCENES; do
    if [ "$sc" = bayer ] && [ $has_bayer = 0 ]; then
        printf '| bayer | (skipped: this dhpsf has no --bayer option yet) | | | | | | | | | | | | |\n'
        continue
    fi
    scene "$sc"
    d=$OUT/$sc
    cal=$OUT/cal.txt
    in=$d/scene/coded.pgm
    ext=pgm
    extra=
    span="--span-tol 0.5"
    name=$sc
    case $sc in
    rgb)
        in=$d/scene/coded.ppm
        ext=ppm
        ;;
    bayer)
        extra="--bayer RGGB"
        ext=ppm
        ;;
    slant)
        # no window of a slanted plane lies at one depth: every tile is
        # compared with the Hann-weighted mean depth under its window
        span="--span-tol 1e6"
        name="slant (vs window mean)"
        ;;
    esac
    for set in $SETS; do
        r=$d/$set
        case $sc:$set in
        rgb:paper | bayer:paper) cal=$OUT/cal_g.txt ;;
        rgb:* | bayer:*) cal=$OUT/cal_rgb.txt ;;
        esac
        # shellcheck disable=SC2046
        step "dhpsf $sc/$set" "$DHPSF" --calib "$cal" --in "$in" $extra $(options $set) \
            --grid "$r.grid.pfm" --restored "$r.restored.$ext" --depth "$r.depth.pfm"
        "$SIM" evaluate --scene "$d/scene" --grid "$r.grid.pfm" --tile $TILE --q $Q $span \
            --restored "$r.restored.$ext" >"$r.txt" || fail "evaluate $sc/$set failed"
        ps_c=$(value "$r.txt" psnr_coded 2)
        ps_r=$(value "$r.txt" psnr_restored 2)
        gain=$(awk -v a="$ps_r" -v b="$ps_c" 'BEGIN { if (a == "-" || b == "-") print "-"; else printf "%.2f", a - b }')
        flat=$(value "$r.txt" flat_valid 1)
        [ "$flat" = - ] || flat="$flat of $(value "$r.txt" flat_tiles)"
        printf '| %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |\n' "$name" "$(label_of $set)" \
            "$(value "$r.txt" tiles)" "$(value "$r.txt" valid 1)" "$(value "$r.txt" single_depth_tiles)" \
            "$(value "$r.txt" single_depth_valid 1)" "$(value "$r.txt" within_1mm 1)" \
            "$(value "$r.txt" within_2mm 1)" "$(value "$r.txt" rmse 2)" "$(value "$r.txt" worst 2)" "$flat" \
            "$ps_c" "$ps_r" "$gain"
    done
done

t1=$(date +%s)
echo
echo "Scenes ${SIZE} px, depths ${ZN}..${ZF} mm, SNR ~30 (1800 photons at full scale, read noise 2 e, 8 bit);"
echo "calibration ${Z0}..${Z1} mm every ${CAL_STEP} mm (dhpsf-calib); tiles ${TILE}x${TILE} every $((TILE / Q)) px."
echo "Colour: ours restores each channel with its own table (dhpsf-calib on the R, G, B stacks), the paper's"
echo "row uses green's table for all three."
if [ -n "$rgb_note" ]; then
    echo "NOTE: the per-channel calibration was refused, so the colour rows use green's table throughout:"
    echo "  $rgb_note"
fi
echo "Per-run reports: $OUT/<scene>/<options>.txt; $((t1 - t0)) s."
