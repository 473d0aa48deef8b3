/* The report of a rig from landmarks: built line by line while the rig is made. */
#include "rig_report.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>

void fm__report_init(fm__report *r)
{
    r->text[0] = '\0';
    r->length = 0;
    r->warnings = 0;
}

void fm__report_line(fm__report *r, const char *format, ...)
{
    static const char cut[] = "...\n";
    size_t room = sizeof r->text - r->length;
    if (room <= sizeof cut) /* full: the cut mark is already there */
        return;
    va_list ap;
    va_start(ap, format);
    int n = vsnprintf(r->text + r->length, room - sizeof cut, format, ap);
    va_end(ap);
    if (n < 0)
        return;
    if (strncmp(r->text + r->length, "warning: ", 9) == 0)
        r->warnings++;
    if ((size_t)n + 1 >= room - sizeof cut) { /* cut: end with the mark */
        memcpy(r->text + sizeof r->text - sizeof cut, cut, sizeof cut);
        r->length = sizeof r->text - 1;
        return;
    }
    r->length += (size_t)n;
    r->text[r->length++] = '\n';
    r->text[r->length] = '\0';
}
