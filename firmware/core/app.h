/* Firmware application: setup/loop orchestration of link, pipeline and failsafe.
 * One App value lives in the board's main (or the Arduino sketch); no globals. */
#pragma once
#include <stdint.h>
#include "failsafe.h"
#include "link.h"
#include "params.h"
#include "pipeline.h"

/** Timing and bookkeeping the loop keeps besides the pipeline. */
struct AppTiming {
    uint32_t step_cycles;      /* last control step */
    uint32_t step_cycles_max;  /* since the previous telemetry */
    uint32_t loop_cycles;      /* from taking a sensor frame's last byte to its reply queued */
    uint32_t next_heartbeat_us;
    uint32_t last_frame_time_us; /* time_us of the last sensor frame */
    uint16_t overruns;
    uint16_t steps_to_telem;
    int16_t param_list_next;   /* next PARAM_VALUE of a PARAM_REQUEST_LIST, -1 when idle */
    uint8_t last_frame_seq;
    uint8_t overrun_pending;   /* next reply carries OVERRUN */
    uint8_t byte_wakes;        /* loop iterations that only took bytes since the timers last ran */
    uint8_t ranges_in_period;  /* a HIL_RANGES came since the last control step */
    uint8_t telem_deferred;    /* the due telemetry waited one step (it goes out at the next, whatever comes) */
};

/** All firmware state. */
struct App {
    Params params;
    Model model;
    Pipeline pipeline;
    Link link;
    FailsafeState failsafe;
    AppTiming timing;
};

/** Boot: board, defaults, pipeline, link. */
void app_setup(App &app);
/** One loop iteration: parse input until one message is handled, run timers, sleep if idle. */
void app_loop(App &app);
