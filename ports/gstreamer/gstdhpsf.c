/* The dhpsf GStreamer plugin: one element, dhpsfdepth (docs/gstreamer.md). */
#include <gst/gst.h>

#include "gstdhpsfdepth.h"

#ifndef PACKAGE
#define PACKAGE "dhpsf"
#endif
#ifndef DHPSF_GST_VERSION
#define DHPSF_GST_VERSION "0.2.0"
#endif

static gboolean plugin_init(GstPlugin *plugin)
{
    return gst_element_register(plugin, "dhpsfdepth", GST_RANK_NONE, GST_TYPE_DHPSF_DEPTH);
}

GST_PLUGIN_DEFINE(GST_VERSION_MAJOR, GST_VERSION_MINOR, dhpsf,
                  "Depth and all-in-focus restoration from a double-helix PSF camera", plugin_init,
                  DHPSF_GST_VERSION, "unknown", "dhpsf", "dhpsf")
