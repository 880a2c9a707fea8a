/*
 * Solves every QP of a text file with the emitted QP routine and prints,
 * per QP, "status iterations x_0 ... x_{nv-1}" (x with round-trip precision).
 *
 * usage: qp_driver <qps.txt> <max_iter> cold|warm
 * warm: each QP starts from the previous one's working set and, when its H and G equal the
 * previous QP's (compared here, outside the counted call), keeps their factors, as the
 * controller does with its constant H and G.
 * qps.txt (bench/dump_qps.py): first line the QP count; per QP a line
 * "nv nc" and then H (row-major), f, G (row-major; handed to the routine by column), w,
 * whitespace-separated.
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
    double *h, *f, *g, *gt, *w, *x, *h_last, *g_last;
    int nv_last = 0, nc_last = 0, status_last = 5;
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
    h_last = malloc(sizeof(double) * (size_t)(nv_max * nv_max));
    g_last = malloc(sizeof(double) * (size_t)(nc_max * nv_max));
    gt = malloc(sizeof(double) * (size_t)(nc_max * nv_max));
    if (h == NULL || f == NULL || g == NULL || gt == NULL || w == NULL || x == NULL || h_last == NULL || g_last == NULL) {
        fprintf(stderr, "error: out of memory\n");
        return 1;
    }
    for (q = 0; q < count; q++) {
        int nv, nc, k, iterations = 0, status, kept;
        if (fscanf(in, "%d %d", &nv, &nc) != 2 || nv < 1 || nv > nv_max || nc < 0 || nc > nc_max) {
            fprintf(stderr, "error: %s: QP %ld: bad sizes (module: nv <= %d, nc <= %d)\n", argv[1], q, nv_max, nc_max);
            return 1;
        }
        if (!read_values(in, h, (long)nv * nv) || !read_values(in, f, nv) || !read_values(in, g, (long)nc * nv) ||
            !read_values(in, w, nc)) {
            fprintf(stderr, "error: %s: QP %ld is truncated\n", argv[1], q);
            return 1;
        }
        /* kept: the last call got past factoring H (status not 3 not convex, 4 non-finite, 5 invalid) */
        kept = warm && q > 0 && nv == nv_last && nc == nc_last && (status_last < 3 || status_last > 5) &&
               memcmp(h, h_last, sizeof(double) * (size_t)(nv * nv)) == 0 &&
               memcmp(g, g_last, sizeof(double) * (size_t)(nc * nv)) == 0;
        /* the routine takes G by column */
        for (k = 0; k < nc * nv; k++) {
            gt[(k % nv) * nc + k / nv] = g[k];
        }
        status = qp_bench_solve(nv, nc, h, f, gt, w, max_iter, warm, kept, x, &iterations);
        memcpy(h_last, h, sizeof(double) * (size_t)(nv * nv));
        memcpy(g_last, g, sizeof(double) * (size_t)(nc * nv));
        nv_last = nv;
        nc_last = nc;
        status_last = status;
        printf("%d %d", status, iterations);
        for (k = 0; k < nv; k++) {
            printf(" %.17g", x[k]);
        }
        printf("\n");
    }
    fclose(in);
    return 0;
}
