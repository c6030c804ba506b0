/* A switching law as an FMI 2.0 co-simulation unit, stepped once per switching period Ts: a
 * six-step sequence at a fixed frequency f with a duty d per sixth, turning with the sign of
 * the front motor's torque reference.
 *
 *   p = t f,  x = 6 (p - floor(p)),  k = floor(x)   (the sixth of the cycle, 0..5)
 *   vector V(k+1) while x - k < d, else V0;  k -> (6 - k) mod 6 when T* < 0
 *
 * (Takahashi numbering: V1 = 100, V2 = 110, ..., V6 = 101). Outputs the switch states
 * S_a, S_b, S_c as Reals 0 or 1. A test checks the rig's switching-mode run against this
 * closed form. */
#include <math.h>

enum { VR_T, VR_TORQUE_REF, VR_SA, VR_SB, VR_SC, VR_FREQ, VR_DUTY, N_VR };
#define N_STATE 1           /* unused */

#include "fmi2Functions.h"

static const int SWITCHES[7][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0},
                                   {0, 1, 1}, {0, 0, 1}, {1, 0, 1}};

static void unit_defaults(fmi2Real v[], fmi2Real s[]) {
    for (int i = 0; i < N_VR; i++) v[i] = 0.0;
    v[VR_FREQ] = 5.0;
    v[VR_DUTY] = 0.1;
    s[0] = 0.0;
}

static int unit_is_output(fmi2ValueReference vr) { return vr >= VR_SA && vr <= VR_SC; }

static fmi2Status unit_step(fmi2Real v[], fmi2Real s[], fmi2Real t, fmi2Real h) {
    fmi2Real p = v[VR_T] * v[VR_FREQ];
    fmi2Real x = 6.0 * (p - floor(p));
    int k = (int)floor(x);
    if (k > 5) k = 5;
    int vector = 0;
    if (x - k < v[VR_DUTY])
        vector = 1 + (v[VR_TORQUE_REF] < 0.0 ? (6 - k) % 6 : k);
    for (int i = 0; i < 3; i++) v[VR_SA + i] = SWITCHES[vector][i];
    return fmi2OK;
}

#include "fmi2_unit.h"
