/* The fmi2 functions of pythonfmu's own binary that pneucosim's FMU loaders (linux64.c, win64.c) call
 * after the guard has accepted a call (fmi2_guarded.h).
 *
 * With fmi2Instantiate and fmi2FreeInstance, which each loader resolves itself, these are all the FMI
 * 2.0 functions of the common API and of co-simulation that pythonfmu 0.7.0's binary exports; the
 * loaders export the same 34 (tests/test_portable.py checks that the two export lists are equal).
 * fmi2_guarded.h calls the lifecycle, get/set and fmi2DoStep pointers; the FMU-state, derivative,
 * cancel and status functions are answered by the guard and never reach pythonfmu.
 *
 * PNEUCOSIM_FORWARDED(X) expands to X(name, parameters, arguments) for each function; the types come
 * from the FMI 2.0 headers (fmi2Functions.h, shipped with fmpy).
 */
#ifndef PNEUCOSIM_FMI2_FORWARD_H
#define PNEUCOSIM_FMI2_FORWARD_H

#define PNEUCOSIM_FORWARDED(X) \
    X(fmi2SetDebugLogging, (fmi2Component c, fmi2Boolean loggingOn, size_t nCategories, \
                            const fmi2String categories[]), (c, loggingOn, nCategories, categories)) \
    X(fmi2SetupExperiment, (fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance, \
                            fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime), \
      (c, toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime)) \
    X(fmi2EnterInitializationMode, (fmi2Component c), (c)) \
    X(fmi2ExitInitializationMode, (fmi2Component c), (c)) \
    X(fmi2Terminate, (fmi2Component c), (c)) \
    X(fmi2Reset, (fmi2Component c), (c)) \
    X(fmi2GetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]), \
      (c, vr, nvr, value)) \
    X(fmi2GetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]), \
      (c, vr, nvr, value)) \
    X(fmi2GetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]), \
      (c, vr, nvr, value)) \
    X(fmi2GetString, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]), \
      (c, vr, nvr, value)) \
    X(fmi2SetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]), \
      (c, vr, nvr, value)) \
    X(fmi2SetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, \
                       const fmi2Integer value[]), (c, vr, nvr, value)) \
    X(fmi2SetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, \
                       const fmi2Boolean value[]), (c, vr, nvr, value)) \
    X(fmi2SetString, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, \
                      const fmi2String value[]), (c, vr, nvr, value)) \
    X(fmi2GetFMUstate, (fmi2Component c, fmi2FMUstate *state), (c, state)) \
    X(fmi2SetFMUstate, (fmi2Component c, fmi2FMUstate state), (c, state)) \
    X(fmi2FreeFMUstate, (fmi2Component c, fmi2FMUstate *state), (c, state)) \
    X(fmi2SerializedFMUstateSize, (fmi2Component c, fmi2FMUstate state, size_t *size), (c, state, size)) \
    X(fmi2SerializeFMUstate, (fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size), \
      (c, state, bytes, size)) \
    X(fmi2DeSerializeFMUstate, (fmi2Component c, const fmi2Byte bytes[], size_t size, \
                                fmi2FMUstate *state), (c, bytes, size, state)) \
    X(fmi2GetDirectionalDerivative, (fmi2Component c, const fmi2ValueReference vUnknown_ref[], \
                                     size_t nUnknown, const fmi2ValueReference vKnown_ref[], \
                                     size_t nKnown, const fmi2Real dvKnown[], fmi2Real dvUnknown[]), \
      (c, vUnknown_ref, nUnknown, vKnown_ref, nKnown, dvKnown, dvUnknown)) \
    X(fmi2SetRealInputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, \
                                    const fmi2Integer order[], const fmi2Real value[]), \
      (c, vr, nvr, order, value)) \
    X(fmi2GetRealOutputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, \
                                     const fmi2Integer order[], fmi2Real value[]), \
      (c, vr, nvr, order, value)) \
    X(fmi2DoStep, (fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize, \
                   fmi2Boolean noSetFMUStatePriorToCurrentPoint), \
      (c, currentCommunicationPoint, communicationStepSize, noSetFMUStatePriorToCurrentPoint)) \
    X(fmi2CancelStep, (fmi2Component c), (c)) \
    X(fmi2GetStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Status *value), (c, s, value)) \
    X(fmi2GetRealStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Real *value), (c, s, value)) \
    X(fmi2GetIntegerStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Integer *value), (c, s, value)) \
    X(fmi2GetBooleanStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value), (c, s, value)) \
    X(fmi2GetStringStatus, (fmi2Component c, const fmi2StatusKind s, fmi2String *value), (c, s, value))

/* One pointer per function, set when pythonfmu's binary is loaded (only an instance of pythonfmu's
 * reaches them: none exists before that). */
#define PNEUCOSIM_POINTER(name, parameters, arguments) static name##TYPE *real_##name;

#endif
