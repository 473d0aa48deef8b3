/* The report a rig from landmarks keeps (fm_rig_get_report): its text, one finding a line,
 * built while the rig is made. Lines starting with "warning: " are counted as warnings. */
#ifndef FM_RIG_REPORT_H
#define FM_RIG_REPORT_H

#include <stddef.h>
#include <stdint.h>

#define FM__REPORT_SIZE 8192

typedef struct fm__report {
    char text[FM__REPORT_SIZE]; /* NUL-terminated; lines past the end are cut, marked "..." */
    size_t length;
    uint32_t warnings;
} fm__report;

void fm__report_init(fm__report *r);

/* Appends one line (printf format, no "\n"). */
#if defined(__GNUC__) || defined(__clang__)
__attribute__((format(printf, 2, 3)))
#endif
void fm__report_line(fm__report *r, const char *format, ...);

#endif
