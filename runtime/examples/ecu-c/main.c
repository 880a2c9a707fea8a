/*
 * ECU integration example: the clearance controller in a 50 Hz loop over a
 * recorded sensor feed. Each input line: t_s XN2_rpm WF_kg_s T5_K CLR_mil
 * XACT_mil PLA_pct (the UACT measurement is the command this loop applied
 * last sample). Each output line: t_s command_mil status qp_iterations.
 *
 * On a real ECU the loop body runs from the 20 ms task and the sensor feed
 * comes from the I/O layer; nothing here allocates or uses the math library.
 */
#include <stdio.h>
#include "tcc_transient_hydraulic.h"

static tcc_transient_hydraulic_state controller; /* all mutable state; no globals inside the library */

int main(void)
{
    double t, v[6];
    tcc_transient_hydraulic_real applied_mil = 0;
    int first = 1;
    tcc_transient_hydraulic_init(&controller);
    while (scanf("%lf %lf %lf %lf %lf %lf %lf", &t, &v[0], &v[1], &v[2], &v[3], &v[4], &v[5]) == 7) {
        tcc_transient_hydraulic_real y[TCC_TRANSIENT_HYDRAULIC_NY];
        tcc_transient_hydraulic_output out;
        if (first) {
            applied_mil = (tcc_transient_hydraulic_real)v[4]; /* at rest: the command is where the actuator is */
            first = 0;
        }
        y[0] = (tcc_transient_hydraulic_real)v[0];
        y[1] = (tcc_transient_hydraulic_real)v[1];
        y[2] = (tcc_transient_hydraulic_real)v[2];
        y[3] = (tcc_transient_hydraulic_real)v[3];
        y[4] = (tcc_transient_hydraulic_real)v[4];
        y[5] = applied_mil;
        out = tcc_transient_hydraulic_step(&controller, y, (tcc_transient_hydraulic_real)v[5], NULL);
        applied_mil = out.command_mil;
        printf("%.2f %.5f %d %d\n", t, (double)out.command_mil, (int)out.status, out.qp_iterations);
    }
    return 0;
}
