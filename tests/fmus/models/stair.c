/* A counter of whole seconds: a time event at every integer time t (s) sets it to floor(t);
 * when it reaches `last` (> 0) the model asks to end the simulation. */

static void model_update(Instance *m) { (void)m; }

static bool model_event(Instance *m) {
    double whole = floor(m->time + 1e-12 * (1.0 + fabs(m->time)));
    if (time_reached(m, m->v[VR_counter].i32 + 1.0)) m->v[VR_counter].i32 = (int32_t)whole;
    m->terminate = m->v[VR_last].i32 > 0 && m->v[VR_counter].i32 >= m->v[VR_last].i32;
    return false;
}

static double model_next_event_time(const Instance *m) { return m->v[VR_counter].i32 + 1.0; }
