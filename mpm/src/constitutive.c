/* constitutive.c -- the callable stress update (tests and diagnostics); the algorithm and
 * its references are in constitutive.h, which the step loop inlines. */
#include "constitutive.h"

void mpm_stress_update(const mpm_material *m, double s[4], const double L[4], double hoop_rate,
                       double rho, double dt, double *g, double dmu)
{
    stress_update_inline(m, s, L, hoop_rate, rho, dt, g, dmu);
}
