/*
 * Replays a measurement feed through one generated C controller, one step
 * call per line, for instruction counting under callgrind
 * (--toggle-collect=<prefix>_step --dump-after=<prefix>_step).
 *
 * Build: gcc -std=c99 -O2 -DCTL_PREFIX=<prefix> -I<generated dir> step_driver.c <prefix>.c
 * Feed (stdin), one step a line: XN2_rpm WF_kg_s T5_K CLR_mil XACT_mil UACT_mil PLA_pct
 * Prints a checksum of the commands so that nothing is optimised away; with
 * -DBENCH_PRINT_COMMANDS also every step's command [mil] and QP iterations
 * (bench/commands.sh compares two generators' controllers with them).
 */
#include <stdio.h>

#define CTL_STR2(x) #x
#define CTL_STR(x) CTL_STR2(x)
#define CTL_CAT2(a, b) a##b
#define CTL_CAT(a, b) CTL_CAT2(a, b)
#define CTL(name) CTL_CAT(CTL_PREFIX, name)
#include CTL_STR(CTL_PREFIX.h)

static CTL(_state) controller;

int main(void)
{
    double v[7];
    double checksum = 0.0;
    long steps = 0;
    CTL(_init)(&controller);
    while (scanf("%lf %lf %lf %lf %lf %lf %lf", &v[0], &v[1], &v[2], &v[3], &v[4], &v[5], &v[6]) == 7) {
        CTL(_real) y[6];
        CTL(_output) out;
        int k;
        for (k = 0; k < 6; k++) {
            y[k] = (CTL(_real))v[k];
        }
        out = CTL(_step)(&controller, y, (CTL(_real))v[6], NULL);
        checksum += (double)out.command_mil + (double)out.qp_iterations;
#ifdef BENCH_PRINT_COMMANDS
        printf("%.17g %d\n", (double)out.command_mil, out.qp_iterations);
#endif
        steps++;
    }
    printf("%ld steps, checksum %.6f\n", steps, checksum);
    return 0;
}
