/*
 * step.c: the exported controller in a C program.
 *
 *   iadrc export c --preset tuned --controller iadrc --vehicle paper --out build/iadrc-c
 *   cc -std=c99 -Wall -Wextra -Werror -O2 -I build/iadrc-c examples/c/step.c \
 *       build/iadrc-c/iadrc.c -lm -o build/step && build/step
 *
 * Three control periods at hover with a 1 m altitude step: per line the step,
 * the wrench [f_t, tau_x, tau_y, tau_z] (N, N m), the rotor speeds (rad/s) and
 * how many rotors were clipped. In flight code, meas comes from the state
 * estimator and the rotor speeds go to the motor drivers every T.
 */
#include <stdio.h>
#include <stdlib.h>

#include "iadrc.h"

int main(void) {
    double meas[12] = {0};                    /* x, y, z, u, v, w, phi, theta, psi, p, q, r (NED) */
    double ref[6] = {0, 0, 0, 0, 0, 0};       /* x, y, altitude (up), phi, theta, psi */
    double wrench[4], omega[4];
    int clipped = 0, k;
    void *ctl = malloc(iadrc_state_size());   /* malloc: aligned for double */
    if (ctl == NULL) return 1;
    if (iadrc_reset(ctl, meas, ref) != IADRC_OK) {   /* NaN, or beyond IADRC_INPUT_BOUND */
        free(ctl);
        return 1;
    }
    ref[2] = 1.0;                             /* climb 1 m */
    for (k = 0; k < 3; ++k) {
        iadrc_step(ctl, k * iadrc_parameters.named.T, meas, ref, wrench);
        iadrc_rotor_speeds(wrench, omega, &clipped);
        printf("%d %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %d\n", k, wrench[0],
               wrench[1], wrench[2], wrench[3], omega[0], omega[1], omega[2], omega[3], clipped);
    }
    free(ctl);
    return 0;
}
