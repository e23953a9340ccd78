/*
 * exporting-c-main.c: the exported controller called from a C program
 * (docs/tutorials/exporting-c.md). Ten control periods of a 10 deg roll step from
 * hover at 1 m, the vehicle held level (as on a test bench). Per line:
 * the step k, the wrench [f_t, tau_x, tau_y, tau_z] (N, N m), the four rotor speeds
 * (rad/s) and how many of them were clipped at their limits.
 */
#include <stdio.h>
#include <stdlib.h>

#include "iadrc.h"

int main(void) {
    /* the 12 states of eq. (2), NED: x, y, z, u, v, w, phi, theta, psi, p, q, r */
    double meas[12] = {0};
    /* the references: x, y, altitude (up), phi, theta, psi (m, rad) */
    double ref[6] = {0, 0, 1.0, 0, 0, 0};
    double wrench[4], omega[4];
    const double deg = 3.14159265358979323846 / 180.0;
    int clipped = 0, k;
    void *ctl = malloc(iadrc_state_size());     /* malloc: aligned for double */

    if (ctl == NULL) return 1;
    meas[2] = -1.0;                             /* 1 m up: z is down in NED */
    if (iadrc_reset(ctl, meas, ref) != IADRC_OK) {
        free(ctl);
        return 1;
    }
    ref[3] = 10.0 * deg;                        /* the roll step */
    for (k = 0; k < 10; ++k) {
        iadrc_step(ctl, k * iadrc_parameters.named.T, meas, ref, wrench);
        if (iadrc_rotor_speeds(wrench, omega, &clipped) != IADRC_OK) {
            free(ctl);
            return 1;
        }
        printf("%d %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %d\n", k, wrench[0],
               wrench[1], wrench[2], wrench[3], omega[0], omega[1], omega[2], omega[3],
               clipped);
    }
    free(ctl);
    return 0;
}
