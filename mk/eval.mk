# make eval: depth and restoration on real photographs through three phase
# elements, scored per pixel, held-out third reported apart (eval/run.py,
# docs/accuracy.md), the oracle split of eval/limits.py; then the fixed build against the float one on the same
# frames (scripts/agree.sh). tests/cli/test_eval.sh runs a subset with bounds in
# make check. Python is Debian's (the benchmark only, never the library).
# The 1920x1080 set (eval/cases1080.txt, its own held-out third) takes about
# 2.5 times the 640x448 set's time (625 s against 248 s on a loaded 2-core
# machine), so it is a target of its own: make eval-1080, or EVAL_1080=1
# make eval for both.
EVAL_PY ?= /usr/bin/python3
EVAL_PKGS := python3-numpy python3-scipy python3-pil python3-skimage opencv-doc
EVAL_1080 ?= 0
.PHONY: eval eval-1080 eval-1080-run deps-eval
deps-eval:
	@sh scripts/deps.sh $(EVAL_PKGS)
eval: deps-build deps-eval all
	@$(MAKE) --no-print-directory FIXED=1 B=build/fixed build/fixed/dhpsf >/dev/null
	@rm -rf out/eval
	@B=$(B) $(EVAL_PY) eval/run.py --out out/eval
	@echo; echo '## What limits within ±2 mm (eval/limits.py)'; echo; $(EVAL_PY) eval/limits.py out/eval
	@B=$(B) sh scripts/agree.sh
	@if [ "$(EVAL_1080)" = 1 ]; then $(MAKE) --no-print-directory eval-1080-run; fi
eval-1080: deps-build deps-eval all
	@$(MAKE) --no-print-directory FIXED=1 B=build/fixed build/fixed/dhpsf >/dev/null
	@$(MAKE) --no-print-directory eval-1080-run
eval-1080-run:
	@rm -rf out/eval1080
	@echo; echo '# make eval: the 1920x1080 set (eval/cases1080.txt)'; echo
	@B=$(B) $(EVAL_PY) eval/run.py --case-file eval/cases1080.txt --out out/eval1080
	@echo; echo '## What limits within ±2 mm at 1920x1080 (eval/limits.py)'; echo; $(EVAL_PY) eval/limits.py out/eval1080
	@B=$(B) E=out/eval1080 sh scripts/agree.sh
EXTRA_CHECK_DEPS += deps-eval
