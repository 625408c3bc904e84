/* textout.h: results as text, fast: the shortest-digits round-trip decimal form of a double
 * (Grisu2, Loitsch 2010, "Printing floating-point numbers quickly and accurately with
 * integers", PLDI) in Python's repr style, and CSV rows of a row-major table.
 *
 * Why here: a 0.5-orbit SFU run sampled at 0.02 s is 5.3 million numbers; Python's repr
 * formats them in ~3 s, this in a tenth of that.  Grisu2's digits always read back to the
 * same double (strtod(ft_format_double(v)) == v, bit for bit); in rare cases (~0.1 % of
 * arbitrary doubles) they are longer than, or differ in the last digit from, the shortest
 * closest string that repr gives. */
#ifndef FLEXFMU_TEXTOUT_H
#define FLEXFMU_TEXTOUT_H

#include <stdint.h>

/* the longest form ft_format_double writes: "-2.2250738585072014e-308" */
#define FT_DOUBLE_MAX_CHARS 24

/* Writes v into out (no terminating NUL), as Python's repr would lay it out: fixed
 * notation for decimal exponents -4..15 ("0.0001", "123.0"), else "1.5e-05", "1e+16";
 * "nan", "inf", "-inf", "0.0", "-0.0".  Returns the number of characters. */
int ft_format_double(double v, char *out);

/* Writes rows x cols values (row-major), "," between values and "\r\n" after each row
 * (csv.writer's dialect), into out of capacity cap bytes.  Returns the bytes written, or
 * -1 when cap < ft_csv_capacity(rows, cols) (nothing is written then). */
int64_t ft_csv_rows(const double *a, int64_t rows, int64_t cols, char *out, int64_t cap);

/* The capacity ft_csv_rows needs in the worst case. */
int64_t ft_csv_capacity(int64_t rows, int64_t cols);

/* Entry i (0..86) of the cached powers 10^(-348 + 8 i) ~= f 2^e, f normalized to 64 bits:
 * exposed so a test can recompute the table with exact integers.  Returns 0, or -1 for i
 * out of range. */
int ft_cached_power(int i, uint64_t *f, int *e);

#endif
