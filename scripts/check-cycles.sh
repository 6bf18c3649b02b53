#!/bin/sh
# The core's object files call no one who calls them back: no two objects
# each use a symbol the other defines (issue #17). Prints every such pair.
#   sh scripts/check-cycles.sh build/core      (or build/fixed/core)
dir=${1:-build/core}
NM=${NM:-nm}
tmp=$(mktemp -d) || exit 2
trap 'rm -rf "$tmp"' EXIT
for o in "$dir"/*.o; do
    b=$(basename "$o" .o)
    $NM "$o" | awk '$2 ~ /^[TDBRC]$/ { print $3 }' | sort -u > "$tmp/$b.def"
    $NM -u "$o" | awk '{ print $NF }' | sort -u > "$tmp/$b.use"
done
bad=0
for a in "$tmp"/*.def; do
    A=$(basename "$a" .def)
    for b in "$tmp"/*.def; do
        B=$(basename "$b" .def)
        [ "$A" \< "$B" ] || continue
        ab=$(comm -12 "$tmp/$A.use" "$b" | head -1)
        ba=$(comm -12 "$tmp/$B.use" "$a" | head -1)
        if [ -n "$ab" ] && [ -n "$ba" ]; then
            echo "cycle: $A uses $ab of $B, $B uses $ba of $A"
            bad=1
        fi
    done
done
[ $bad = 0 ] && echo "no call cycle among $(ls "$dir"/*.o | wc -l) objects in $dir"
exit $bad
