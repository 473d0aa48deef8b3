/* Just enough JSON to read a tool's output file: values are walked in place on an fm__text
 * cursor (so every error has a line and column), members the reader does not want are
 * skipped whole, and nesting is bounded so that no input can exhaust the stack. */
#ifndef FM_JSON_H
#define FM_JSON_H

#include "text.h"

/* Deepest nesting of arrays and objects accepted. */
#define FM__JSON_DEPTH_MAX 64

/* Skips white space, line breaks included. */
void fm__json_space(fm__text *t);

/* 1 and moves past c when c is the next byte after white space, else 0. */
int fm__json_eat(fm__text *t, char c);

/* A string at the cursor, its content decoded into buf (size bytes, NUL-terminated; a longer
 * string fails; buf NULL checks the string and keeps nothing). Returns FM_OK or FM_ERR_PARSE
 * with err set at the offending byte. */
fm_result fm__json_string(fm__text *t, char *buf, size_t size, fm_error *err);

/* A member's name and the ':' after it. A name too long for buf is read as "" (no reader
 * wants it). Returns FM_OK or FM_ERR_PARSE. */
fm_result fm__json_member(fm__text *t, char *buf, size_t size, fm_error *err);

/* A number at the cursor. Returns FM_OK or FM_ERR_PARSE. */
fm_result fm__json_number(fm__text *t, double *out, fm_error *err);

/* Skips any one value (depth: the nesting it is found at). Returns FM_OK or FM_ERR_PARSE. */
fm_result fm__json_skip(fm__text *t, int depth, fm_error *err);

/* Fails with FM_ERR_PARSE at the cursor: "name:line:column: expected <what>, found ...". */
fm_result fm__json_expected(const fm__text *t, const char *what, fm_error *err);

#endif
