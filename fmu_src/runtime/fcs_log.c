/* Logging; see fcs_log.h. */
#include "fcs_log.h"

#include <stdarg.h>
#include <stdio.h>

static void log_vemit(const FcsLogger *log, FcsStatus status, const char *category, const char *fmt,
                 va_list ap) {
    char message[1024];
    if (!log || !log->emit) return;
    vsnprintf(message, sizeof message, fmt, ap);
    log->emit(log->ctx, status, category, message);
}

void fcs_logf(const FcsLogger *log, FcsStatus status, const char *category, const char *fmt,
              ...) {
    va_list ap;
    va_start(ap, fmt);
    log_vemit(log, status, category, fmt, ap);
    va_end(ap);
}

FcsStatus fcs_advise(const FcsLogger *log, int strict, const char *fmt, ...) {
    const FcsStatus status = strict ? FCS_WARNING : FCS_OK;
    va_list ap;
    va_start(ap, fmt);
    log_vemit(log, status, FCS_CATEGORY_WARNING, fmt, ap);
    va_end(ap);
    return status;
}
