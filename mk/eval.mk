# make eval: measured depth accuracy and restoration quality on simulated
# scenes (scripts/eval.sh, docs/accuracy.md). tests/cli/test_eval.sh runs a
# smaller set with bounds as part of make check.
.PHONY: eval
eval: deps-build all
	@$(MAKE) --no-print-directory FIXED=1 B=build/fixed build/fixed/dhpsf >/dev/null
	@B=$(B) sh scripts/eval.sh
	@B=$(B) sh scripts/agree.sh
