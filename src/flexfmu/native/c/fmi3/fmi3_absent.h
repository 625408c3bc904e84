/* fmi3_absent.h: the FMI 3.0 functions of what a native flexfmu FMU does not have, for both FMI
 * 3.0 wrappers (fmi3_api.c, the spacecraft; ../simple_fmu/sfm_fmi3.c, orbit and controller):
 * the value types without variables, binaries and clocks.  Each refuses every value reference
 * (an empty call returns fmi3OK) and the getters zero what they can.
 *
 * The includer defines, before including it:
 *   FMI3_ABSENT_SET_GUARD(fn), FMI3_ABSENT_GET_GUARD(fn)  the state check of a set / get in
 *       fmi3Status fn(fmi3Instance instance, ...), declaring what the refusals use;
 *   FMI3_ABSENT_REFUSE(fn, type_name, tail)  the fmi3Status refusing the nValueReferences
 *       valueReferences of function fn (a string) as variables of type_name, tail appended;
 *   FMI3_ABSENT_CLOCK_GUARD(fn), FMI3_ABSENT_CLOCK_RW_GUARD(fn)  the state checks of the
 *       interval and shift functions, and of fmi3GetClock / fmi3SetClock;
 *   FMI3_ABSENT_NO_CLOCKS(fn)  the fmi3Status of a clock function fn (a string).
 * and invokes FMI3_NO_SET_GET(Type, ctype, zero) for its types without variables beyond
 * FMI3_NO_COMMON_TYPES (those of every flexfmu FMU), and FMI3_NO_CLOCKS. */
#ifndef FMI3_ABSENT_H
#define FMI3_ABSENT_H

#define FMI3_NO_SET_GET(T, ctype, zero) \
    fmi3Status fmi3Set##T(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                          const ctype values[], size_t nValues) { \
        FMI3_ABSENT_SET_GUARD(fmi3Set##T); \
        (void)values, (void)nValues; \
        return FMI3_ABSENT_REFUSE("fmi3Set" #T, #T, "; nothing set"); \
    } \
    fmi3Status fmi3Get##T(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                          ctype values[], size_t nValues) { \
        FMI3_ABSENT_GET_GUARD(fmi3Get##T); \
        for (size_t i = 0; values && i < nValues; i++) values[i] = zero; \
        return FMI3_ABSENT_REFUSE("fmi3Get" #T, #T, ""); \
    }

#define FMI3_NO_COMMON_TYPES \
    FMI3_NO_SET_GET(Float32, fmi3Float32, 0.0f) \
    FMI3_NO_SET_GET(Int8, fmi3Int8, 0) \
    FMI3_NO_SET_GET(UInt8, fmi3UInt8, 0) \
    FMI3_NO_SET_GET(Int16, fmi3Int16, 0) \
    FMI3_NO_SET_GET(UInt16, fmi3UInt16, 0) \
    FMI3_NO_SET_GET(UInt32, fmi3UInt32, 0) \
    FMI3_NO_SET_GET(Int64, fmi3Int64, 0) \
    FMI3_NO_SET_GET(UInt64, fmi3UInt64, 0) \
    FMI3_NO_SET_GET(String, fmi3String, "") \
    fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], \
                             size_t nValueReferences, const size_t valueSizes[], const fmi3Binary values[], \
                             size_t nValues) { \
        FMI3_ABSENT_SET_GUARD(fmi3SetBinary); \
        (void)valueSizes, (void)values, (void)nValues; \
        return FMI3_ABSENT_REFUSE("fmi3SetBinary", "Binary", "; nothing set"); \
    } \
    fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], \
                             size_t nValueReferences, size_t valueSizes[], fmi3Binary values[], size_t nValues) { \
        FMI3_ABSENT_GET_GUARD(fmi3GetBinary); \
        for (size_t i = 0; valueSizes && values && i < nValues; i++) { \
            valueSizes[i] = 0; \
            values[i] = NULL; \
        } \
        return FMI3_ABSENT_REFUSE("fmi3GetBinary", "Binary", ""); \
    }

/* the interval and shift functions of clocks: the arguments after the value references */
#define FMI3_NO_INTERVAL_HEAD(fn) \
    fmi3Status fn(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
#define FMI3_NO_INTERVAL_BODY(fn) \
        FMI3_ABSENT_CLOCK_GUARD(fn); \
        (void)valueReferences; \
        return FMI3_ABSENT_NO_CLOCKS(#fn); \
    }
#define FMI3_NO_INTERVAL1(fn, t1, a1) FMI3_NO_INTERVAL_HEAD(fn) t1 a1[]) { (void)a1; FMI3_NO_INTERVAL_BODY(fn)
#define FMI3_NO_INTERVAL2(fn, t1, a1, t2, a2) \
    FMI3_NO_INTERVAL_HEAD(fn) t1 a1[], t2 a2[]) { (void)a1, (void)a2; FMI3_NO_INTERVAL_BODY(fn)
#define FMI3_NO_INTERVAL3(fn, t1, a1, t2, a2, t3, a3) \
    FMI3_NO_INTERVAL_HEAD(fn) t1 a1[], t2 a2[], t3 a3[]) { (void)a1, (void)a2, (void)a3; FMI3_NO_INTERVAL_BODY(fn)

#define FMI3_NO_CLOCKS \
    fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], \
                            size_t nValueReferences, fmi3Clock values[]) { \
        FMI3_ABSENT_CLOCK_RW_GUARD(fmi3GetClock); \
        (void)valueReferences, (void)values; \
        return FMI3_ABSENT_NO_CLOCKS("fmi3GetClock"); \
    } \
    fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], \
                            size_t nValueReferences, const fmi3Clock values[]) { \
        FMI3_ABSENT_CLOCK_RW_GUARD(fmi3SetClock); \
        (void)valueReferences, (void)values; \
        return FMI3_ABSENT_NO_CLOCKS("fmi3SetClock"); \
    } \
    FMI3_NO_INTERVAL2(fmi3GetIntervalDecimal, fmi3Float64, intervals, fmi3IntervalQualifier, qualifiers) \
    FMI3_NO_INTERVAL3(fmi3GetIntervalFraction, fmi3UInt64, counters, fmi3UInt64, resolutions, \
                      fmi3IntervalQualifier, qualifiers) \
    FMI3_NO_INTERVAL1(fmi3GetShiftDecimal, fmi3Float64, shifts) \
    FMI3_NO_INTERVAL2(fmi3GetShiftFraction, fmi3UInt64, counters, fmi3UInt64, resolutions) \
    FMI3_NO_INTERVAL1(fmi3SetIntervalDecimal, const fmi3Float64, intervals) \
    FMI3_NO_INTERVAL2(fmi3SetIntervalFraction, const fmi3UInt64, counters, const fmi3UInt64, resolutions) \
    FMI3_NO_INTERVAL1(fmi3SetShiftDecimal, const fmi3Float64, shifts) \
    FMI3_NO_INTERVAL2(fmi3SetShiftFraction, const fmi3UInt64, counters, const fmi3UInt64, resolutions)

#endif
