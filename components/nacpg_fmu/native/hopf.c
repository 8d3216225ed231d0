/* HopfCPG.fmu's model: nacpg.hopf.HopfCPG (eq. 1, explicit Euler) as the FMU adapter
 * hopf_slave.HopfCPG drives it, bit for bit. Each function names the Python one it mirrors.
 */
#include <math.h>
#include <stdio.h>

#include "cpg_common.h"
#include "model.h"

struct model {
    double value[CPG_SHARED_VALUES]; /* CpgSlave.values: omega, A_k, dphi_k, alpha, h */
    cpg_oscillators osc;
    double omega[CPG_JOINTS], amplitude[CPG_JOINTS], phase[CPG_JOINTS];
};

/* HopfCPG.reset(start_radius=1.0) */
static void reset(model *m) {
    m->osc.steps = 0;
    m->osc.time = 0.0;
    for (int i = 0; i < CPG_JOINTS; i++) {
        const cpg_complex z = cpg_mul(cpg_real(1.0 * m->amplitude[i]), cpg_exp(cpg_j_times(m->phase[i])));
        m->osc.x[i] = z.re;
        m->osc.y[i] = z.im;
    }
}

/* HopfCPG.theta, as CpgSlave keeps it */
static void read_theta(model *m) {
    for (int i = 0; i < CPG_JOINTS; i++) {
        m->osc.theta[i] = m->osc.y[i];
    }
}

/* CpgSlave.rebuild with hopf_slave.HopfCPG.make_model: HopfCPG.__init__ from the stored values */
static void rebuild(model *m) {
    cpg_graph_build(&m->osc.graph, 0, m->value[CPG_V_H]);
    cpg_lag_phases(m->value, m->phase);
    for (int i = 0; i < CPG_JOINTS; i++) {
        m->omega[i] = m->value[CPG_V_OMEGA];
        m->amplitude[i] = m->value[CPG_V_A + i];
    }
    reset(m);
    read_theta(m);
}

/* HopfCPG.diverged */
static int diverged(const model *m) {
    for (int i = 0; i < CPG_JOINTS; i++) {
        if (!isfinite(m->osc.x[i]) || !isfinite(m->osc.y[i])) {
            return 1;
        }
    }
    return 0;
}

/* HopfCPG._step: a diverging state overflows to inf/nan, never traps */
static void step(model *m) {
    const double dt = MODEL_BASE_STEP, alpha = m->value[CPG_V_ALPHA];
    cpg_complex z[CPG_JOINTS], rotated[CPG_JOINTS];
    for (int i = 0; i < CPG_JOINTS; i++) {
        z[i] = cpg_complex_of(m->osc.x[i], m->osc.y[i]);
    }
    cpg_rotate(m->phase, z, rotated);
    for (int i = 0; i < CPG_JOINTS; i++) {
        const cpg_complex zi = z[i];
        const cpg_complex coupling = cpg_coupling(&m->osc.graph, i, m->phase[i], rotated);
        const double r2 = zi.re * zi.re + zi.im * zi.im;
        const double a = m->amplitude[i];
        const cpg_complex field = cpg_complex_of(alpha * (a * a - r2), m->omega[i]);
        const cpg_complex derivative = cpg_add(cpg_mul(field, zi), coupling);
        m->osc.x[i] = zi.re + derivative.re * dt;
        m->osc.y[i] = zi.im + derivative.im * dt;
    }
}

/* -- model.h ------------------------------------------------------------------------------------- */
size_t model_size(void) { return sizeof(struct model); }

/* hopf_slave.HopfCPG.__init__: every variable at its start value (the variable table's). */
void model_defaults(model *m) {
    cpg_starts(m->value, cpg_shared_slot);
    rebuild(m);
}

model_status model_set_real(model *m, unsigned int vr, double value, int running, char *why, size_t size) {
    cpg_slot s;
    const cpg_stored stored = cpg_store(m->value, cpg_shared_slot, vr, value, running, &s, why, size);
    if (stored == CPG_REBUILD) {
        rebuild(m);
    } else if (stored == CPG_APPLY && s.input == CPG_OMEGA) { /* set_omega: every oscillator */
        for (int k = 0; k < CPG_JOINTS; k++) m->omega[k] = value;
    } else if (stored == CPG_APPLY && s.input == CPG_AMPLITUDE) { /* set_amplitude: applied at once */
        m->amplitude[s.joint] = value;
    } else if (stored == CPG_APPLY && s.input == CPG_LAG) { /* set_lags: the set phases of the chain */
        cpg_lag_phases(m->value, m->phase);
    } /* alpha and h are fixed: the wrapper refuses them while running */
    return stored == CPG_REFUSED ? MODEL_ERROR : MODEL_OK;
}

double model_get_real(const model *m, unsigned int vr) {
    double value = 0.0;
    cpg_slot s;
    if (!cpg_output(&m->osc, vr, &value) && cpg_shared_slot(vr, &s)) {
        value = m->value[s.index];
    }
    return value;
}

model_status model_check(const model *m, char *why, size_t size) {
    double phase[CPG_JOINTS];
    if (cpg_check_values(m->value, cpg_shared_slot, why, size) ||
        cpg_check_oscillators(&m->osc, 0, m->value[CPG_V_H], why, size)) {
        return MODEL_ERROR;
    }
    cpg_lag_phases(m->value, phase);
    for (int i = 0; i < CPG_JOINTS; i++) {
        if (m->omega[i] != m->value[CPG_V_OMEGA] || m->amplitude[i] != m->value[CPG_V_A + i] ||
            m->phase[i] != phase[i]) {
            snprintf(why, size,
                     "oscillator %d has omega = %g, amplitude = %g, phase = %g, not those of the set "
                     "omega, A_%d and lags",
                     i + 1, m->omega[i], m->amplitude[i], m->phase[i], i + 1);
            return MODEL_ERROR;
        }
    }
    return MODEL_OK;
}

/* CpgSlave.exit_initialization_mode */
model_status model_initialize(model *m, char *why, size_t size) {
    (void)why;
    (void)size;
    rebuild(m);
    return MODEL_OK;
}

/* hopf_slave.HopfCPG.advance over HopfCPG.step_while_finite: the whole step, or none of it when
 * the state would stop being finite, so that no inf or NaN reaches a connected FMU */
model_status model_step(model *m, int count, char *why, size_t size) {
    const cpg_oscillators before = m->osc;
    for (int k = 0; k < count; k++) {
        step(m);
    }
    if (diverged(m)) {
        m->osc = before;
        snprintf(why, size,
                 "the Hopf CPG diverges (its state would not be finite) in the step from t = %g s; it "
                 "stays at its last finite state and the step is refused",
                 m->osc.time);
        return MODEL_DISCARD;
    }
    cpg_clock(&m->osc, count);
    read_theta(m);
    return MODEL_OK;
}
