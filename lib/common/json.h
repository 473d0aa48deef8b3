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

/* "true" (1) or "false" (0) at the cursor. Returns FM_OK or FM_ERR_PARSE. */
fm_result fm__json_bool(fm__text *t, int *out, fm_error *err);

/* A number at the cursor read as the float nearest its text (not through a double, so text
 * written by fm__format_float reads back bit for bit). Returns FM_OK, FM_ERR_PARSE, or
 * FM_ERR_NOT_FINITE for a number beyond the float range, as the text loaders do. */
fm_result fm__json_float(fm__text *t, float *out, fm_error *err);

/* A whole number in [0, max] at the cursor (max at most 2^53). Returns FM_OK or FM_ERR_PARSE. */
fm_result fm__json_uint(fm__text *t, uint64_t max, uint64_t *out, fm_error *err);

/* The elements of the array, or the members of the object, at the cursor (depth: the nesting
 * it is found at), counted without moving the cursor. Returns FM_OK or FM_ERR_PARSE. */
fm_result fm__json_count(const fm__text *t, int depth, size_t *out, fm_error *err);

/* Moves the cursor from the array at it to the start of its element `index`, for a reader that
 * kept only the array's place and now reports an element of it. Returns FM_OK, or
 * FM_ERR_PARSE (no such element). */
fm_result fm__json_element(fm__text *t, size_t index, int depth, fm_error *err);

#endif
