/* The texts of Python's exceptions that pymath.h stands for. */
#include "pymath.h"

const char *py_error_text(py_error err)
{
    switch (err) {
    case PY_ZERO_DIVISION: return "ZeroDivisionError: float division by zero";
    case PY_DOMAIN: return "ValueError: math domain error";
    case PY_RANGE: return "OverflowError: math range error";
    case PY_INT_INF: return "OverflowError: cannot convert float infinity to integer";
    case PY_INT_NAN: return "ValueError: cannot convert float NaN to integer";
    default: return "no error";
    }
}

const char *py_error_class(py_error err)
{
    switch (err) {
    case PY_ZERO_DIVISION: return "ZeroDivisionError";
    case PY_DOMAIN: case PY_INT_NAN: return "ValueError";
    case PY_RANGE: case PY_INT_INF: return "OverflowError";
    default: return "";
    }
}
