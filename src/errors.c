/* Error strings and build identity. */
#include "dhpsf/dhpsf.h"

const char *dhpsf_strerror(int err)
{
    switch (err) {
    case DHPSF_OK: return "success";
    case DHPSF_ERR_ARG: return "invalid argument";
    case DHPSF_ERR_SIZE: return "buffer or workspace too small";
    case DHPSF_ERR_ALIGN: return "workspace misaligned";
    case DHPSF_ERR_FORMAT: return "unsupported format";
    case DHPSF_ERR_CAL_VERSION: return "calibration: missing or unsupported version";
    case DHPSF_ERR_CAL_SYNTAX: return "calibration: syntax error";
    case DHPSF_ERR_CAL_TRUNCATED: return "calibration: truncated";
    case DHPSF_ERR_CAL_NONFINITE: return "calibration: NaN or infinite value";
    case DHPSF_ERR_CAL_RANGE: return "calibration: value or count out of range";
    case DHPSF_ERR_CAL_MONOTONE: return "calibration: z(theta) not strictly monotone";
    case DHPSF_ERR_STATE: return "call out of order";
    case DHPSF_ERR_IO: return "I/O error";
    case DHPSF_ERR_DEVICE_LOST: return "device lost";
    case DHPSF_ERR_FRAME_SIZE: return "frame size does not fit the configuration";
    case DHPSF_ERR_CAL_CRC: return "calibration: checksum mismatch";
    case DHPSF_ERR_SAMPLE: return "an input sample is not a finite number (NaN or infinity)";
    case DHPSF_ERR_RUNNER: return "runner failed or uses more workers than the workspace holds";
    default: return "unknown error";
    }
}

dhpsf_arith_kind dhpsf_arith(void)
{
#if DHPSF_FIXED
    return DHPSF_ARITH_FIXED;
#else
    return DHPSF_ARITH_FLOAT;
#endif
}

const char *dhpsf_arithmetic(void)
{
#if DHPSF_FIXED
    return "fixed";
#else
    return "float";
#endif
}
