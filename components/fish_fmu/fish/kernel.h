/* The fish kernel's interface (kernel.c), shared by kernel.c itself and by the native FMU model
 * (native/fish.c), so the declarations and sizes cannot drift from the definitions. ctypes
 * (fish/kernel.py) declares the same five functions on its side.
 *
 * p is the packed parameter array of fish.bodies.Layout.packed(); state and deriv hold
 * FISH_STATE_SIZE values, cmd FISH_JOINTS, extra FISH_EXTRA_SIZE, out FISH_OUTPUT_SIZE. Each
 * returns 0, or nonzero for a layout with too many strip points or strips not listed body by body
 * (as fish.bodies.build_layout lists them), or a singular mass matrix.
 */
#ifndef NACPG_COSIM_FISH_KERNEL_H
#define NACPG_COSIM_FISH_KERNEL_H

#define FISH_BODIES 6      /* head, tail links 1-4, caudal fin */
#define FISH_JOINTS 4
#define FISH_STATE_SIZE 16 /* x, y, psi, x_dot, y_dot, r, theta_1..4, theta_dot_1..4, 2 energies */
#define FISH_EXTRA_SIZE 10 /* torques[4], power, dissipation, kinetic energy, momentum[3] */
#define FISH_OUTPUT_SIZE 21 /* fish.model.OUTPUT_NAMES */
#define FISH_MAX_POINTS 64 /* force points: strips + surge drag + fin */
#define FISH_WHOLE_TOLERANCE 1e-9 /* fish.model.WHOLE_TOLERANCE: a duration/h this close to n is n sub-steps */

int fish_rhs(const double *p, const double *state, const double *cmd, double *deriv);
int fish_evaluate(const double *p, const double *state, const double *cmd, double *deriv, double *extra);
int fish_outputs(const double *p, const double *state, const double *cmd, double *out);
int fish_advance(const double *p, double *state, const double *cmd, double h, int steps, int substeps, double *out);
int fish_integrate(const double *p, double *state, const double *cmd, double duration, double h, double *out);

#endif
