/* Every output equals its input (one pair per type); x' = u_float64. */

#define FEED(type) (m->v[VR_y_##type] = m->v[VR_u_##type])

static void model_update(Instance *m) {
    FEED(float64); FEED(int32); FEED(boolean); FEED(enumeration);
#if FMI_VERSION == 3
    FEED(float32); FEED(int8); FEED(uint8); FEED(int16); FEED(uint16); FEED(uint32);
    FEED(int64); FEED(uint64); FEED(binary);
#endif
    m->v[VR_der_x].f64 = m->v[VR_u_float64].f64;
}

static bool model_event(Instance *m) { (void)m; return false; }

static double model_next_event_time(const Instance *m) { (void)m; return INFINITY; }
