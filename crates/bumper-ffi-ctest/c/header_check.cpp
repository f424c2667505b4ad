// bumper.h from C++: the header compiles as C++ (extern "C", no C-only syntax) and its
// functions link with C linkage.
#include "bumper.h"

extern "C" int bumper_cpp_header_check(void) {
    bumper_tick_input in{};
    in.mode = BUMPER_MODE_RULE;
    bumper_stats st{};
    return bumper_pipeline_step(nullptr, &in, nullptr, 0) == BUMPER_ERR_NULL &&
           bumper_pipeline_stats(nullptr, &st) == BUMPER_ERR_NULL && bumper_pipeline_nv(nullptr) == 0;
}
