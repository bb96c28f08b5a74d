/* Dahlquist's test equation driven by an input: x' = -k x + u. */

#define F64(name) (m->v[VR_##name].f64)

static void model_update(Instance *m) { F64(der_x) = -F64(k) * F64(x) + F64(u); }

static bool model_event(Instance *m) { (void)m; return false; }

static double model_next_event_time(const Instance *m) { (void)m; return INFINITY; }
