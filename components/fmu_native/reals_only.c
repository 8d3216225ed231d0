/* The Boolean and String half of model.h for a model whose variables are all Real (HopfCPG,
 * RoboticFish): the wrapper checks every value reference's type first, so these only ever
 * answer a model's own mistake. Add this file to such a model's sources. */
#include <stdio.h>

#include "model.h"

model_status model_set_boolean(model *m, unsigned int vr, int value, int running, char *why, size_t size) {
    (void)m, (void)vr, (void)value, (void)running;
    snprintf(why, size, "%s has no Boolean variables", MODEL_IDENTIFIER);
    return MODEL_ERROR;
}

model_status model_set_string(model *m, unsigned int vr, const char *value, int running, char *why, size_t size) {
    (void)m, (void)vr, (void)value, (void)running;
    snprintf(why, size, "%s has no String variables", MODEL_IDENTIFIER);
    return MODEL_ERROR;
}

int model_get_boolean(const model *m, unsigned int vr) {
    (void)m, (void)vr;
    return 0;
}

const char *model_get_string(const model *m, unsigned int vr) {
    (void)m, (void)vr;
    return "";
}
