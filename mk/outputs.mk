# The depth outputs other tools read (docs/outputs.md): tests/cli/test_depth_outputs.sh
# reads them back with standard readers, Debian's Pillow, NumPy and meshio.
.PHONY: deps-outputs
deps-outputs:
	@sh scripts/deps.sh python3-numpy python3-pil python3-meshio
DEPS_TARGETS += deps-outputs
