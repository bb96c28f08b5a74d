/* Status codes and the logger every part of the runtime reports through.
 *
 * Messages go to the importer through an FcsLogger (the FMI layer's callback behind it).
 * Three kinds:
 *   errors     status FCS_ERROR, category logStatusError: the call fails;
 *   advisories category logStatusWarning: a condition the user should know of that does not
 *              invalidate the result by itself (a range warning, a near-singular decoupling
 *              matrix, a solver step that does not resolve the dynamics).  Their status is
 *              FCS_OK, so strict importers (which stop at the first warning status) carry on;
 *              with the FMU parameter `strict` = 1 it is FCS_WARNING;
 *   debug      status FCS_OK, other categories, only while debug logging is on. */
#ifndef FCS_LOG_H
#define FCS_LOG_H

/* Numerically equal to fmi2Status and fmi3Status. */
typedef enum { FCS_OK = 0, FCS_WARNING = 1, FCS_DISCARD = 2, FCS_ERROR = 3, FCS_FATAL = 4 } FcsStatus;

#define FCS_CATEGORY_ERROR "logStatusError"
#define FCS_CATEGORY_WARNING "logStatusWarning"

/* Where messages go: emit(ctx, status, category, message). */
typedef struct {
    void (*emit)(void *ctx, FcsStatus status, const char *category, const char *message);
    void *ctx;
} FcsLogger;

#if defined(__GNUC__)
#define FCS_PRINTF(fmt, first) __attribute__((format(printf, fmt, first)))
#else
#define FCS_PRINTF(fmt, first)
#endif

/* Formats one message (at most 1023 characters) and emits it. */
void fcs_logf(const FcsLogger *log, FcsStatus status, const char *category, const char *fmt,
              ...) FCS_PRINTF(4, 5);

/* Logs an advisory; returns its status: FCS_WARNING if `strict`, else FCS_OK. */
FcsStatus fcs_advise(const FcsLogger *log, int strict, const char *fmt, ...) FCS_PRINTF(3, 4);

/* The larger (worse) of two statuses. */
static inline FcsStatus fcs_worst(FcsStatus a, FcsStatus b) { return a > b ? a : b; }

#endif
