/* Result tables as CSV text (see csvfmt.c). */
#ifndef CSVFMT_H
#define CSVFMT_H

#include <stddef.h>

enum { CSVFMT_REAL = 0, CSVFMT_INT32 = 1, CSVFMT_INT64 = 2, CSVFMT_BOOL = 3 };
enum { CSVFMT_MAX_FIELD = 25 }; /* "-2.2250738585072014e-308" is 24 characters */

/* v as the shortest decimal that reads back to v (Python's repr without a trailing ".0"); writes at
 * most CSVFMT_MAX_FIELD characters, no terminating NUL; returns the number written. */
size_t csvfmt_double(double v, char *out);

/* Rows row0 .. row1 - 1 of the columns (columns[c] points at element 0 of a column of kind kinds[c]),
 * comma-separated, one line each. Returns the number of characters written, -1 if capacity is below
 * (row1 - row0) * (n_columns * CSVFMT_MAX_FIELD + 1). */
long csvfmt_rows(const void *const *columns, const int *kinds, int n_columns, long row0, long row1,
                 char *out, size_t capacity);

#endif
