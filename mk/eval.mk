# make eval: depth and restoration on real photographs through three phase
# elements, scored per pixel, held-out third reported apart (eval/run.py,
# docs/accuracy.md), the oracle split of eval/limits.py; then the fixed build against the float one on the same
# frames (scripts/agree.sh). tests/cli/test_eval.sh runs a subset with bounds in
# make check. Python is Debian's (the benchmark only, never the library).
EVAL_PY ?= /usr/bin/python3
EVAL_PKGS := python3-numpy python3-scipy python3-pil python3-skimage opencv-doc
.PHONY: eval deps-eval
deps-eval:
	@sh scripts/deps.sh $(EVAL_PKGS)
eval: deps-build deps-eval all
	@$(MAKE) --no-print-directory FIXED=1 B=build/fixed build/fixed/dhpsf >/dev/null
	@rm -rf out/eval
	@B=$(B) $(EVAL_PY) eval/run.py --out out/eval
	@echo; echo '## What limits within ±2 mm (eval/limits.py)'; echo; $(EVAL_PY) eval/limits.py out/eval
	@B=$(B) sh scripts/agree.sh
EXTRA_CHECK_DEPS += deps-eval
