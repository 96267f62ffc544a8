/* The FMI 2.0 logger the master hands to every FMU. An FMU's message is a printf format with variadic
 * arguments, which ctypes cannot pass on to Python: this formats it and forwards the text to the function
 * the componentEnvironment names (fmi/logproxy.py). No globals: what to forward to travels in that pointer.
 *
 * A message holding a %n conversion is forwarded as it stands and never formatted: %n writes through a
 * pointer the FMU never passed (issue 25: "%n" in a third-party FMU's message crashed the master). */
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fmi2FunctionTypes.h"

typedef void (*Forward)(void *target, fmi2String instance, int status, fmi2String category, fmi2String text);

typedef struct {
    Forward forward;
    void *target;
} LogProxy;

/* True when `format` has a %n conversion ("%%" is a literal percent sign). */
static int writes_through_pointer(const char *format)
{
    const char *p = format;
    while ((p = strchr(p, '%')) != NULL) {
        p++;
        if (*p == '%') {
            p++;
            continue;
        }
        p += strspn(p, "-+ #0123456789.*'hlLqjzt");
        if (*p == 'n') return 1;
        if (*p == '\0') return 0;
    }
    return 0;
}

void vsj_log_proxy(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    const LogProxy *proxy = (const LogProxy *)env;
    char text[4096];
    va_list args;
    if (proxy == NULL || proxy->forward == NULL) return;
    if (message == NULL) message = "";
    if (writes_through_pointer(message)) {
        proxy->forward(proxy->target, instance, (int)status, category, message);
        return;
    }
    va_start(args, message);
    vsnprintf(text, sizeof text, message, args);
    va_end(args);
    proxy->forward(proxy->target, instance, (int)status, category, text);
}

/* The logger's address for Python (ctypes takes the address of an exported function from here). */
void *vsj_log_proxy_address(void) { return (void *)(size_t)&vsj_log_proxy; }
