/* A minimal native co-simulation host for the tests: dlopen an extracted FMU's binary, instantiate it with a
 * logger that prints, and report. No Python of its own. Usage: c_host FMI_VERSION BINARY TOKEN RESOURCE_URI
 * Exit: 0 instantiated and freed, 3 instantiation refused (NULL), 2 usage or loading error. */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmi3Functions.h"

static void logger2(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                 fmi2String message, ...) {
    (void)env; (void)name; (void)category;
    va_list ap;
    va_start(ap, message);
    printf("[%d] ", status);
    vprintf(message, ap);
    printf("\n");
    va_end(ap);
}

static void logger3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)env; (void)category;
    printf("[%d] %s\n", status, message);
}

int main(int argc, char **argv) {
    if (argc != 5) return 2;
    void *lib = dlopen(argv[2], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { printf("dlopen: %s\n", dlerror()); return 2; }
    if (strcmp(argv[1], "2") == 0) {
        fmi2InstantiateTYPE *inst = (fmi2InstantiateTYPE *)dlsym(lib, "fmi2Instantiate");
        fmi2FreeInstanceTYPE *free_ = (fmi2FreeInstanceTYPE *)dlsym(lib, "fmi2FreeInstance");
        fmi2CallbackFunctions cb = {logger2, calloc, free, NULL, NULL};
        fmi2Component c = inst("host", fmi2CoSimulation, argv[3], argv[4], &cb, fmi2False, fmi2True);
        if (!c) { printf("instantiate refused\n"); fflush(stdout); return 3; }
        free_(c);
    } else {
        fmi3InstantiateCoSimulationTYPE *inst =
            (fmi3InstantiateCoSimulationTYPE *)dlsym(lib, "fmi3InstantiateCoSimulation");
        fmi3FreeInstanceTYPE *free_ = (fmi3FreeInstanceTYPE *)dlsym(lib, "fmi3FreeInstance");
        fmi3Instance c = inst("host", argv[3], argv[4], fmi3False, fmi3True, fmi3False, fmi3False, NULL, 0, NULL,
                              logger3, NULL);
        if (!c) { printf("instantiate refused\n"); fflush(stdout); return 3; }
        free_(c);
    }
    printf("instantiated\n");
    return 0;
}
