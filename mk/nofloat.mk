# The firmware example (examples/firmware/fw_main.c, README.md there): the
# FIXED=1 library through its integer interface, the calibration as the C
# header dhpsf-caltool makes of examples/firmware/camera.cal.
#   make check-nofloat   links it for Cortex-M4 with -mfloat-abi=soft and
#                        --gc-sections and fails if the image holds any soft-float
#                        helper or libm function; reports its size
#   $(B)/examples/fw-host  the same source built for this machine with -DFW_HOST
#                        (prints what it measured); tests/platform/test_firmware.sh
#                        runs it against build/fixed's library
NOFLOAT_B := build/m4-fixed
NOFLOAT_CFLAGS := -O2 -mcpu=cortex-m4 -mthumb -mfloat-abi=soft -ffunction-sections -fdata-sections
FW_DIR := examples/firmware
FW_CALIB_H := $(B)/examples/fw_calib.h

$(FW_CALIB_H): $(FW_DIR)/camera.cal $(B)/dhpsf-caltool
	@mkdir -p $(@D)
	$(B)/dhpsf-caltool convert $< $@ --name fw_calib

# host build: -lm because without --gc-sections the unused text helpers link too
$(B)/examples/fw-host: $(FW_DIR)/fw_main.c $(FW_CALIB_H) $(LIB)
	$(CC) $(CFLAGS) $(LDFLAGS) -std=c99 -Wall -Wextra -Werror -DFW_HOST -Iinclude -I$(B)/examples \
	    -o $@ $< $(LIB) -lm

.PHONY: check-nofloat
check-nofloat: $(FW_CALIB_H)
	@sh scripts/deps.sh gcc-arm-none-eabi libnewlib-arm-none-eabi
	@$(MAKE) --no-print-directory FIXED=1 B=$(NOFLOAT_B) CROSS_COMPILE=arm-none-eabi- PIC= \
	  CFLAGS="$(NOFLOAT_CFLAGS)" $(NOFLOAT_B)/libdhpsf.a >/dev/null
	@arm-none-eabi-gcc $(NOFLOAT_CFLAGS) -std=c99 -Wall -Wextra -Werror -Iinclude -I$(dir $(FW_CALIB_H)) \
	  $(FW_DIR)/fw_main.c $(NOFLOAT_B)/libdhpsf.a --specs=nosys.specs -Wl,--gc-sections -o $(NOFLOAT_B)/fw.elf
	@sh $(FW_DIR)/check_nofloat.sh $(NOFLOAT_B)/fw.elf
EXTRA_CHECK_DEPS += check-nofloat
