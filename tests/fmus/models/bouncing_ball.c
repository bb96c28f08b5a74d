/* A ball falling under gravity g (m/s^2) from height h (m), bouncing with restitution e:
 * h' = v, v' = -g; state event h <= 0 while falling: v := -e v. Once a bounce leaves it slower
 * than v_min (m/s) the ball rests (h = v = 0, no more events); with stop_at_rest the model
 * then asks to end the simulation. */
#include <float.h>

#define F64(name) (m->v[VR_##name].f64)

static bool resting(const Instance *m) { return F64(h) == 0 && F64(v) == 0; }

static void model_update(Instance *m) {
    F64(der_h) = F64(v);
    F64(der_v) = resting(m) ? 0.0 : -F64(g);
    F64(impact_indicator) = resting(m) ? 1.0 : F64(h);
}

static bool model_event(Instance *m) {
    if (F64(h) > 0 || F64(v) >= 0) return false;
    F64(h) = DBL_MIN; /* just above the ground: the indicator leaves zero upwards */
    F64(v) = -F64(e) * F64(v);
    if (F64(v) < F64(v_min)) F64(h) = F64(v) = 0.0;
    m->terminate = m->v[VR_stop_at_rest].b && resting(m);
    return true;
}

static double model_next_event_time(const Instance *m) { (void)m; return INFINITY; }
