/*
 * Solves every QP of a text file with the emitted QP routine and prints,
 * per QP, "status iterations x_0 ... x_{nv-1}" (x with round-trip precision).
 *
 * usage: qp_driver <qps.txt> <max_iter> cold|warm
 * qps.txt (bench/dump_qps.py): first line the QP count; per QP a line
 * "nv nc" and then H (row-major), f, G (row-major), w, whitespace-separated.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "qp_solve_unit.h"

static int read_values(FILE *in, double *a, long n)
{
    long k;
    for (k = 0; k < n; k++) {
        if (fscanf(in, "%lf", &a[k]) != 1) {
            return 0;
        }
    }
    return 1;
}

int main(int argc, char **argv)
{
    FILE *in;
    long count, q;
    int max_iter, warm;
    const int nv_max = qp_bench_nv_max(), nc_max = qp_bench_nc_max();
    double *h, *f, *g, *w, *x;
    if (argc != 4 || (strcmp(argv[3], "cold") != 0 && strcmp(argv[3], "warm") != 0)) {
        fprintf(stderr, "usage: qp_driver <qps.txt> <max_iter> cold|warm\n");
        return 2;
    }
    max_iter = atoi(argv[2]);
    warm = strcmp(argv[3], "warm") == 0;
    in = fopen(argv[1], "r");
    if (in == NULL || fscanf(in, "%ld", &count) != 1) {
        fprintf(stderr, "error: cannot read %s\n", argv[1]);
        return 1;
    }
    h = malloc(sizeof(double) * (size_t)(nv_max * nv_max));
    f = malloc(sizeof(double) * (size_t)nv_max);
    g = malloc(sizeof(double) * (size_t)(nc_max * nv_max));
    w = malloc(sizeof(double) * (size_t)nc_max);
    x = malloc(sizeof(double) * (size_t)nv_max);
    if (h == NULL || f == NULL || g == NULL || w == NULL || x == NULL) {
        fprintf(stderr, "error: out of memory\n");
        return 1;
    }
    for (q = 0; q < count; q++) {
        int nv, nc, k, iterations = 0, status;
        if (fscanf(in, "%d %d", &nv, &nc) != 2 || nv < 1 || nv > nv_max || nc < 0 || nc > nc_max) {
            fprintf(stderr, "error: %s: QP %ld: bad sizes (module: nv <= %d, nc <= %d)\n", argv[1], q, nv_max, nc_max);
            return 1;
        }
        if (!read_values(in, h, (long)nv * nv) || !read_values(in, f, nv) || !read_values(in, g, (long)nc * nv) ||
            !read_values(in, w, nc)) {
            fprintf(stderr, "error: %s: QP %ld is truncated\n", argv[1], q);
            return 1;
        }
        status = qp_bench_solve(nv, nc, h, f, g, w, max_iter, warm, x, &iterations);
        printf("%d %d", status, iterations);
        for (k = 0; k < nv; k++) {
            printf(" %.17g", x[k]);
        }
        printf("\n");
    }
    fclose(in);
    return 0;
}
