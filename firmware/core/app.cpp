/* Message handlers and timers of the firmware (see hil/dialect/mecanum_hil.xml). */
#include "app.h"
#include "board.h"
#include "build_id.h"
#include "fault_inject.h"
#include "mathf.h"

/* HIL_STATUS_* and HIL_CONTROLLER_* come from the generated dialect header (mavlink_cfg.h) */
static const uint16_t PARAM_INDEX_REJECTED = 65535; /* PARAM_VALUE.param_index of a refused set */
static const uint8_t PARAM_TYPE_REAL32 = 9;         /* MAV_PARAM_TYPE_REAL32 (common.xml, not built in) */
static const uint32_t HEARTBEAT_PERIOD_US = 1000000UL;

static uint8_t ctrl_mode(const App &app)
{
    return app.model.adaptive ? HIL_CONTROLLER_AH2 : HIL_CONTROLLER_H2;
}

static void send_heartbeat(App &app)
{
    mavlink_msg_heartbeat_pack_chan(MH_SYSID, MH_COMPID, MAVLINK_COMM_0, &app.link.tx, MAV_TYPE_GROUND_ROVER,
                                    MAV_AUTOPILOT_GENERIC, 0, board_boot_count(), MAV_STATE_ACTIVE);
    link_send_tx(app.link);
}

static void send_firmware_info(App &app)
{
    char board[8];
    memset(board, 0, sizeof board);
    const char *name = board_name();
    for (uint8_t i = 0; i < sizeof board && name[i] != '\0'; ++i) board[i] = name[i];
    mavlink_msg_hil_firmware_info_pack_chan(MH_SYSID, MH_COMPID, MAVLINK_COMM_0, &app.link.tx,
                                            MH_FW_VERSION, MH_DIALECT_HASH, MH_BUILD_ID,
                                            board_cycle_hz(), board_sram_static(), MH_PARAM_COUNT,
                                            board);
    link_send_tx(app.link);
}

static void send_telemetry(App &app)
{
    float lam[3], pos[3];
    adapt_values(app.pipeline.adapt, lam);
    if (!app.model.adaptive)
        for (uint8_t i = 0; i < 3; ++i) lam[i] = app.model.lam0[i];
    const EstimatorState &est = app.pipeline.est;
    estimator_position(est, pos);
    pos[2] = est.theta;
    const LinkCounters &c = app.link.count;
    mavlink_msg_hil_telemetry_pack_chan(
        MH_SYSID, MH_COMPID, MAVLINK_COMM_0, &app.link.tx, app.timing.last_frame_time_us, lam, pos,
        est.vel, app.timing.loop_cycles, app.timing.step_cycles_max, board_micros() / 1000UL,
        c.frames_ok, c.crc_errors, c.rejected, c.seq_gaps, app.timing.overruns,
        board_stack_high_water(), app.failsafe.losses);
    link_send_tx(app.link);
    app.timing.step_cycles_max = 0;
}

static void send_param_value(App &app, int16_t index, const char *name, float value, uint16_t reported_index)
{
    mavlink_msg_param_value_pack_chan(MH_SYSID, MH_COMPID, MAVLINK_COMM_0, &app.link.tx, name, value,
                                      PARAM_TYPE_REAL32, MH_PARAM_COUNT, reported_index);
    (void)index;
    link_send_tx(app.link);
}

static void send_param_by_index(App &app, int16_t index)
{
    char name[MH_PARAM_NAME_LEN];
    if (!params_name(index, name)) return;
    send_param_value(app, index, name, app.params.value[index], (uint16_t)index);
}

static void send_actuator(App &app, uint32_t time_us, const float torque[4], const int16_t duty[4],
                          uint32_t cycles, uint8_t status)
{
    mavlink_msg_hil_actuator_pack_chan(MH_SYSID, MH_COMPID, MAVLINK_COMM_0, &app.link.tx, time_us, torque,
                                       cycles, app.timing.last_frame_seq, status, ctrl_mode(app), duty);
    link_send_tx(app.link);
}

/* HIL_BOARD_SENSORS: what a board's own drivers read and the step ran on (boards that read their pins) */
static void send_board_sensors(App &app, const StepInput &in, const uint16_t range_mm[MH_RANGER_COUNT],
                               uint8_t board_sensors)
{
    const uint16_t no_ranges[MH_RANGER_COUNT] = {0, 0, 0, 0, 0, 0};
    const uint8_t flags = ((board_sensors & BOARD_RANGES_NEW) ? 1 : 0) | ((board_sensors & BOARD_DRIVER_FAULT) ? 2 : 0);
    mavlink_msg_hil_board_sensors_pack_chan(MH_SYSID, MH_COMPID, MAVLINK_COMM_0, &app.link.tx, in.time_us,
                                            in.sensors.enc, in.sensors.gyro_z, in.sensors.heading, in.battery_mv,
                                            flags, (flags & 1) ? range_mm : no_ranges);
    link_send_tx(app.link);
}

static uint8_t target_is_us(uint8_t sys, uint8_t comp)
{
    return (sys == 0 || sys == MH_SYSID) && (comp == 0 || comp == MH_COMPID);
}

static uint8_t all_finite(const float *v, uint8_t n)
{
    for (uint8_t i = 0; i < n; ++i)
        if (!is_finite(v[i])) return 0;
    return 1;
}

static void apply_model(App &app, const Model &old)
{
    model_from_params(app.params, app.model);
    const Model &m = app.model;
    if (m.adaptive != old.adaptive || m.lam0[0] != old.lam0[0] || m.lam0[1] != old.lam0[1] ||
        m.lam0[2] != old.lam0[2])
        adapt_reset(app.pipeline.adapt, m);
}

static void on_param_set(App &app, const mavlink_message_t &msg)
{
    mavlink_param_set_t ps;
    mavlink_msg_param_set_decode(&msg, &ps);
    if (!target_is_us(ps.target_system, ps.target_component)) {
        link_reject(app.link);
        return;
    }
    const int16_t index = params_find(ps.param_id);
    if (index < 0) {
        send_param_value(app, index, ps.param_id, NAN, PARAM_INDEX_REJECTED);
        return;
    }
    const Model old = app.model;
    if (params_set(app.params, index, ps.param_value) != PARAM_OK) {
        char name[MH_PARAM_NAME_LEN];
        params_name(index, name);
        send_param_value(app, index, name, app.params.value[index], PARAM_INDEX_REJECTED);
        return;
    }
    apply_model(app, old);
    send_param_by_index(app, index);
}

static void on_reset(App &app, const mavlink_message_t &msg)
{
    mavlink_hil_reset_t rs;
    mavlink_msg_hil_reset_decode(&msg, &rs);
    if (!all_finite(rs.pose, 3)) {
        link_reject(app.link);
        return;
    }
    pipeline_reset(app.pipeline, app.model, rs.pose);
    failsafe_disarm(app.failsafe);
    app.timing.steps_to_telem = app.model.telem_div;
    app.timing.telem_deferred = 0;
    app.timing.step_cycles_max = 0;
    app.timing.overrun_pending = 0;
    send_telemetry(app);
}

static void on_ranges(App &app, const mavlink_message_t &msg)
{
    mavlink_hil_ranges_t rg;
    mavlink_msg_hil_ranges_decode(&msg, &rg);
    ranges_store(app.pipeline.ranges, rg.time_us, rg.range_mm, app.model);
    app.timing.ranges_in_period = 1;
}

static void on_sensor_frame(App &app, const mavlink_message_t &msg)
{
    /* the fields straight into the step's input with the generated getters, not decoded into a copy
     * first (the parser's buffer holds the whole payload, zero-filled past a trimmed end as the decode
     * does; nothing parses until the reply is out) */
    StepInput in;
    mavlink_msg_hil_sensor_frame_get_desired_pos(&msg, in.desired_pos);
    mavlink_msg_hil_sensor_frame_get_desired_vel(&msg, in.desired_vel);
    mavlink_msg_hil_sensor_frame_get_desired_acc(&msg, in.desired_acc);
    if (!all_finite(in.desired_pos, 3) || !all_finite(in.desired_vel, 3) || !all_finite(in.desired_acc, 3)) {
        link_reject(app.link);
        return;
    }
    in.time_us = mavlink_msg_hil_sensor_frame_get_time_us(&msg);
    board_sensor_time(in.time_us);
    if (failsafe_frame(app.failsafe, board_micros())) estimator_rebaseline(app.pipeline.est);
    app.timing.last_frame_seq = msg.seq;
    app.timing.last_frame_time_us = in.time_us;
    mavlink_msg_hil_sensor_frame_get_enc(&msg, in.sensors.enc);
    in.sensors.gyro_z = mavlink_msg_hil_sensor_frame_get_gyro_z(&msg);
    in.sensors.heading = mavlink_msg_hil_sensor_frame_get_heading(&msg);
    in.battery_mv = mavlink_msg_hil_sensor_frame_get_battery_mv(&msg);
    uint16_t range_mm[MH_RANGER_COUNT];
    const uint8_t board_sensors = board_read_sensors(&in.sensors, &in.battery_mv, range_mm);
    if (board_sensors & BOARD_RANGES_NEW) ranges_store(app.pipeline.ranges, in.time_us, range_mm, app.model);

    float torque[4];
    const uint32_t t0 = board_cycles();
    uint8_t status = pipeline_step(app.pipeline, app.model, in, torque);
    const uint32_t cycles = fault_step_report(board_cycles() - t0);
    board_motor_out(torque, app.pipeline.duty);

    if (app.timing.overrun_pending) status |= HIL_STATUS_OVERRUN;
    if (board_sensors & BOARD_DRIVER_FAULT) status |= HIL_STATUS_SENSOR_FAULT;
    app.timing.step_cycles = cycles;
    if (cycles > app.timing.step_cycles_max) app.timing.step_cycles_max = cycles;
    send_actuator(app, in.time_us, torque, app.pipeline.duty, cycles, status);
    if (board_sensors & BOARD_SENSORS_READ) send_board_sensors(app, in, range_mm, board_sensors);
    /* what only the next step needs (the adaptation), after the reply: not in the step's latency */
    pipeline_after_reply(app.pipeline, app.model);

    /* OVERRUN: another frame's worth of bytes already waiting when this step is done */
    app.timing.overrun_pending = board_uart_available() >= app.link.last_frame_bytes ? 1 : 0;
    if (app.timing.overrun_pending) ++app.timing.overruns;

    /* HIL_TELEMETRY never in the period of a HIL_RANGES (the busiest period would carry both): a
     * telemetry due then goes out with the next step instead, once (ranges in every period cannot
     * hold it back longer) */
    if (app.timing.steps_to_telem <= 1) {
        if (app.timing.ranges_in_period && !app.timing.telem_deferred) {
            app.timing.telem_deferred = 1;
        } else {
            app.timing.telem_deferred = 0;
            app.timing.steps_to_telem = app.model.telem_div;
            send_telemetry(app);
        }
    } else {
        --app.timing.steps_to_telem;
    }
    app.timing.ranges_in_period = 0;
}

static void on_message(App &app, const mavlink_message_t &msg)
{
    if (signing_required(msg.msgid) && !app.link.rx_signed) { /* REQUIRE_SIGNED build */
        link_reject(app.link);
        return;
    }
    switch (msg.msgid) {
    case MAVLINK_MSG_ID_HIL_SENSOR_FRAME: on_sensor_frame(app, msg); break;
    case MAVLINK_MSG_ID_HIL_RANGES: on_ranges(app, msg); break;
    case MAVLINK_MSG_ID_HEARTBEAT: send_firmware_info(app); break;
    case MAVLINK_MSG_ID_PARAM_SET: on_param_set(app, msg); break;
    case MAVLINK_MSG_ID_PARAM_REQUEST_LIST: {
        mavlink_param_request_list_t rq;
        mavlink_msg_param_request_list_decode(&msg, &rq);
        if (target_is_us(rq.target_system, rq.target_component)) app.timing.param_list_next = 0;
        else link_reject(app.link);
        break;
    }
    case MAVLINK_MSG_ID_HIL_RESET: on_reset(app, msg); break;
    default: link_reject(app.link); break; /* our own message types coming back */
    }
}

void app_setup(App &app)
{
    board_init();
    params_defaults(app.params);
    model_from_params(app.params, app.model);
    pipeline_init(app.pipeline, app.model);
    link_init(app.link);
    failsafe_disarm(app.failsafe);
    app.failsafe.losses = 0;
    memset(&app.timing, 0, sizeof app.timing);
    app.timing.param_list_next = -1;
    app.timing.steps_to_telem = app.model.telem_div;
    app.timing.next_heartbeat_us = board_micros();
}

static void run_timers(App &app)
{
    const uint32_t now = board_micros();
    if ((int32_t)(now - app.timing.next_heartbeat_us) >= 0) {
        app.timing.next_heartbeat_us += HEARTBEAT_PERIOD_US;
        if ((int32_t)(now - app.timing.next_heartbeat_us) >= 0) app.timing.next_heartbeat_us = now + HEARTBEAT_PERIOD_US;
        send_heartbeat(app);
        signing_tick(app.link.signing, now); /* once a second: board time never wraps unseen */
    }
    if (failsafe_poll(app.failsafe, now, app.model.period_us, app.model.loss_span_us)) {
        const float zero[4] = {0.0f, 0.0f, 0.0f, 0.0f};
        const int16_t stop[4] = {0, 0, 0, 0};
        board_motor_out(zero, stop);
        send_actuator(app, now, zero, stop, 0, HIL_STATUS_LINK_LOSS);
    }
    /* one PARAM_VALUE per iteration, only when it fits without waiting */
    if (app.timing.param_list_next >= 0 && board_uart_tx_free() >= 40) {
        send_param_by_index(app, app.timing.param_list_next);
        if (++app.timing.param_list_next >= MH_PARAM_COUNT) app.timing.param_list_next = -1;
    }
}

/* The timers (heartbeat, link loss, parameter list) run after a message, a wake without bytes (timer
 * tick, TX drained), and on every TIMERS_EVERY-th wake with bytes but no message. */
static const uint8_t TIMERS_EVERY = 16;

void app_loop(App &app)
{
    /* loop_cycles: from taking the frame's last bytes (their parse, the step, the reply), not from
     * the wake: the frame's other bytes may have been parsed in this iteration or before it,
     * depending on when they came (a replay feeds them a few cycles apart from the session) */
    uint32_t t0 = 0;
    uint8_t handled_step = 0, got_bytes = 0, got_message = 0;
    /* bounded: at most one ring's worth of bytes per iteration, stop after a control step */
    for (uint16_t budget = 512; budget > 0;) {
        const uint16_t before = budget;
        const uint8_t done = link_poll(app.link, &budget, &t0);
        if (budget != before) got_bytes = 1;
        if (!done) break;
        got_message = 1;
        const uint8_t is_step = app.link.rx->msgid == MAVLINK_MSG_ID_HIL_SENSOR_FRAME;
        on_message(app, *app.link.rx);
        if (is_step) {
            handled_step = 1;
            break;
        }
    }
    if (!got_bytes || got_message || ++app.timing.byte_wakes >= TIMERS_EVERY) {
        app.timing.byte_wakes = 0;
        run_timers(app);
    }
    if (handled_step) app.timing.loop_cycles = board_cycles() - t0;
    else {
        /* sleep until the bytes the parser needs are in (link_wake_count), also when some came
         * since the ring ran dry: at 1,000,000 baud the loop would otherwise take a frame as it
         * trickles in, awake all along */
        board_uart_wake_at(link_wake_count(app.link));
        board_idle();
    }
}
