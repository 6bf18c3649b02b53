#!/bin/sh
# The README and docs/*.md name files of the tree that exist: every path
# they give under one of the project's folders (in backquotes, as a link
# target or in the text) is checked, relative to the project root or, for
# a link, to the page. Patterns (*, %, NAME, VERSION, ...), build outputs (build/...) and
# URLs are not paths of the tree and are passed over.
#   sh tests/docs/test_paths.sh
root=$(cd "$(dirname "$0")/../.." && pwd)
cd "$root" || exit 1
dirs='tools|ports|tests|mk|scripts|docs|src|include|examples|eval|fuzz'
out=$(mktemp "${TMPDIR:-/tmp}/dhpsf-docpaths.XXXXXX") || exit 1
trap 'rm -f "$out"' EXIT INT TERM
for page in README.md docs/*.md tools/README.md tests/README.md examples/*/README.md; do
    [ -f "$page" ] || continue
    pagedir=$(dirname "$page")
    # `path` and [text](path): one candidate a line, "B path" for a link
    {
        grep -o '`[^`]*`' "$page" | tr -d '`' | tr ' ' '\n' | sed 's/^/A /'
        grep -o '](\([^)#]*\)' "$page" | sed 's/^](/B /'
        # and in the text: a path with a pattern character stays whole, to be passed over
        grep -oE "(^|[^A-Za-z0-9_./-])($dirs)/[A-Za-z0-9_./*%<>+-]*[A-Za-z0-9_*%>]" "$page" |
            sed -E 's/^[^a-z]//; s/^/A /'
    } | while read -r kind p; do
        p=${p%%[,;:)]}
        case $p in
        http*|*'*'*|*%*|*'<'*|*'$'*|*'{'*|*'...'*|*…*|*NAME*|*VERSION*|*KIND*|*WHAT*|*XXX*) continue ;;
        esac
        if [ "$kind" = B ]; then
            case $p in ''|'#'*|mailto:*) continue ;; esac
            f=$pagedir/$p
        else
            echo "$p" | grep -Eq "^($dirs)/[A-Za-z0-9_./+-]*$" || continue
            f=$p
        fi
        if [ ! -e "$f" ]; then echo "FAIL $page: $p (no $f)"; else echo "ok $page: $p"; fi
    done
done >"$out"
checked=$(grep -c '^ok' "$out")
missing=$(grep -c '^FAIL' "$out")
grep '^FAIL' "$out"
# the check itself must have found paths to check
[ "$checked" -ge 20 ] || { echo "FAIL: only $checked paths found in the docs: the extraction is broken"; exit 1; }
if [ "$missing" -gt 0 ]; then echo "$missing of $((checked + missing)) paths in the docs name no file"; exit 1; fi
echo "all $checked paths in the README and docs name files that exist"
