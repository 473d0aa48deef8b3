#include "error.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>

const char *fm_result_string(fm_result result)
{
    switch (result) {
    case FM_OK: return "success";
    case FM_ERR_INVALID_ARG: return "invalid argument";
    case FM_ERR_OUT_OF_MEMORY: return "out of memory";
    case FM_ERR_IO: return "input/output error";
    case FM_ERR_PARSE: return "parse error";
    case FM_ERR_NO_VERTICES: return "mesh has no vertices";
    case FM_ERR_INDEX_RANGE: return "index out of range";
    case FM_ERR_DEGENERATE: return "degenerate polygon";
    case FM_ERR_NOT_FINITE: return "value is NaN or infinite";
    case FM_ERR_BAD_STRIDE: return "bad stride";
    case FM_ERR_NOT_FOUND: return "not found";
    case FM_ERR_DUPLICATE_NAME: return "duplicate name";
    case FM_ERR_RANGE: return "value out of range";
    case FM_ERR_TOO_LARGE: return "too large";
    default: return "unknown result code";
    }
}

static void set(fm_error *err, fm_result code, uint32_t line, uint32_t column, const char *prefix,
                const char *fmt, va_list ap)
{
    err->code = code;
    err->line = line;
    err->column = column;
    int n = 0;
    if (prefix)
        n = snprintf(err->message, sizeof err->message, "%s:%u:%u: ", prefix, (unsigned)line,
                     (unsigned)column);
    if (n < 0)
        n = 0;
    if ((size_t)n < sizeof err->message)
        vsnprintf(err->message + n, sizeof err->message - (size_t)n, fmt, ap);
}

fm_result fm__fail(fm_error *err, fm_result code, const char *fmt, ...)
{
    if (err) {
        va_list ap;
        va_start(ap, fmt);
        set(err, code, 0, 0, NULL, fmt, ap);
        va_end(ap);
    }
    return code;
}

fm_result fm__fail_at(fm_error *err, fm_result code, const char *name, uint32_t line,
                      uint32_t column, const char *fmt, ...)
{
    if (err) {
        va_list ap;
        va_start(ap, fmt);
        set(err, code, line, column, name ? name : "<memory>", fmt, ap);
        va_end(ap);
    }
    return code;
}

fm_result fm__fail_in(fm_error *err, fm_result code, const char *where, const char *fmt, va_list ap)
{
    if (err) {
        err->code = code;
        err->line = 0;
        err->column = 0;
        int n = snprintf(err->message, sizeof err->message, "%s: ", where);
        if (n >= 0 && (size_t)n < sizeof err->message)
            vsnprintf(err->message + n, sizeof err->message - (size_t)n, fmt, ap);
    }
    return code;
}

fm_result fm__fail_where(fm_error *err, const char *where, fm_result code, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fm__fail_in(err, code, where, fmt, ap);
    va_end(ap);
    return code;
}

fm_result fm__check_desc(fm_error *err, const char *fn, const void *desc, uint32_t struct_size,
                         size_t expected, const void *out, const char *out_name,
                         const char *initialiser)
{
    if (!desc || !out)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: desc and %s must not be NULL", fn, out_name);
    if (struct_size != expected)
        return fm__fail(err, FM_ERR_INVALID_ARG,
                        "%s: desc->struct_size is %u, expected %u (call %s)", fn,
                        (unsigned)struct_size, (unsigned)expected, initialiser);
    return FM_OK;
}

void fm__ok(fm_error *err)
{
    if (err) {
        err->code = FM_OK;
        err->line = 0;
        err->column = 0;
        err->message[0] = '\0';
    }
}

fm_result fm__check_stride(uint32_t stride)
{
    return (stride < 12 || stride % 4 != 0) ? FM_ERR_BAD_STRIDE : FM_OK;
}

const char *fm__errno_text(int e, char *buf, size_t size)
{
#if defined(_WIN32)
    if (strerror_s(buf, size, e) != 0)
        snprintf(buf, size, "error %d", e);
#elif defined(__GLIBC__) && defined(_GNU_SOURCE)
    /* A parent build asked for GNU's strerror_r, which returns the text, maybe not in buf. */
    const char *text = strerror_r(e, buf, size);
    if (text != buf)
        snprintf(buf, size, "%s", text);
#else
    /* The POSIX strerror_r, which returns an int. */
    if (strerror_r(e, buf, size) != 0)
        snprintf(buf, size, "error %d", e);
#endif
    return buf;
}
