/* The one header bindgen reads. build.rs defines EMBRACE_EMBREE4 when it found Embree 4. */
#if defined(EMBRACE_EMBREE4)
#include <embree4/rtcore.h>
#else
#include <embree3/rtcore.h>
#endif
