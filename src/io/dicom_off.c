/* SPDX-License-Identifier: MIT */
/*
 * ec_io_read_dicom in builds without the DICOM reader (WITH_DICOM=0):
 * EC_EUNSUPPORTED, saying how to get it.
 */
#include <string.h>

#include "endocast.h"
#include "ec_io.h"
#include "io_internal.h"

ec_status ec_io_read_dicom(const char *dir, const ec_io_read_options *opt,
                           const char *series_uid, ec_io_volume *out,
                           char *msg, size_t msg_size)
{
    (void)series_uid;
    if (out != NULL)
        memset(out, 0, sizeof *out);
    char local[EC__IO_MSG_LOCAL] = "";
    char *m = msg && msg_size ? msg : local;
    size_t ms = msg && msg_size ? msg_size : sizeof local;
    ec__io_msg(m, ms,
               "%s: DICOM input needs GDCM, which this build does not have "
               "(apt-get install libgdcm-dev and rebuild)",
               dir != NULL ? dir : "(null)");
    return ec__io_report(opt, EC_EUNSUPPORTED, m);
}
