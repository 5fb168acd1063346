/* What core_get and core_set return: 0, or the code of the error ERRORS[code] words. */
enum {
    E_NO_VR = 1,
    E_NO_VALUE_YET,
    E_NOT_FINITE,
    E_FIXED,
    E_NOT_SETTABLE
};

static const char *const ERRORS[] = {
    "",
    "no variable has this value reference",
    "an output has no value before initialization",
    "the value is not finite (NaN or Inf)",
    "a parameter can be set only before initialization ends",
    "an output is not settable"
};
