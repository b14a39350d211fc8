/*
 * abi_check.c: the C ABI's contract, checked from C (run by
 * tests/c_abi.rs): null safety, detection of storage that was never
 * initialised, one error code per refused configuration field, refused
 * setters that change nothing, overlapping tick buffers, and a fish that
 * swims when commanded from the board. Prints "abi_check: N checks passed"
 * and exits 0, or names the first failed check and exits 1.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "shoal_fish.h"

static int checks = 0;

#define CHECK(cond)                                                         \
    do {                                                                    \
        checks++;                                                           \
        if (!(cond)) {                                                      \
            fprintf(stderr, "abi_check: %s:%d: check failed: %s\n",         \
                    __FILE__, __LINE__, #cond);                             \
            return 1;                                                       \
        }                                                                   \
    } while (0)

static ShoalFish fish; /* static: zeroed */

/* init with cfg changed by one field must give `want` and leave `fish` a
 * fish (it was initialised before). */
#define REFUSED(field_stmt, want)                                           \
    do {                                                                    \
        ShoalFishConfig c = base;                                           \
        field_stmt;                                                         \
        CHECK(shoal_fish_init(&fish, &c) == (want));                        \
    } while (0)

int main(void) {
    ShoalFishConfig base;
    ShoalFishStatusOut s;
    uint8_t tx[SHOAL_FISH_TX_BYTES];

    /* Null pointers. */
    CHECK(shoal_fish_config_default(3, NULL) == SHOAL_FISH_STATUS_ERR_NULL);
    CHECK(shoal_fish_init(NULL, &base) == SHOAL_FISH_STATUS_ERR_NULL);
    CHECK(shoal_fish_init(&fish, NULL) == SHOAL_FISH_STATUS_ERR_NULL);
    CHECK(shoal_fish_reset(NULL, 1) == SHOAL_FISH_STATUS_ERR_NULL);
    CHECK(shoal_fish_tick(NULL, 0, NULL, 0, NULL, 0).status == SHOAL_FISH_STATUS_ERR_NULL);
    CHECK(shoal_fish_set_coupling(NULL, 1.0f, NULL, 0, SHOAL_FISH_ESTIMATOR_HOLD, 0) ==
          SHOAL_FISH_STATUS_ERR_NULL);
    CHECK(shoal_fish_clear_coupling(NULL) == SHOAL_FISH_STATUS_ERR_NULL);
    CHECK(shoal_fish_set_battery(NULL, 5.0f) == SHOAL_FISH_STATUS_ERR_NULL);
    CHECK(shoal_fish_command_gait(NULL, 1.0f, 0.0f) == SHOAL_FISH_STATUS_ERR_NULL);
    CHECK(shoal_fish_command_stop(NULL) == SHOAL_FISH_STATUS_ERR_NULL);
    shoal_fish_status(&fish, NULL); /* no-op */
    memset(&s, 0xAB, sizeof s);
    shoal_fish_status(NULL, &s);
    CHECK(s.valid == 0 && s.mode == 0 && s.t_us == 0);

    /* Storage that was never initialised. */
    ShoalFishTick t = shoal_fish_tick(&fish, 1000, NULL, 0, tx, sizeof tx);
    CHECK(t.status == SHOAL_FISH_STATUS_ERR_UNINIT && t.tx_len == 0 && t.angles[0] == 0.0f);
    CHECK(shoal_fish_reset(&fish, 1) == SHOAL_FISH_STATUS_ERR_UNINIT);
    CHECK(shoal_fish_command_gait(&fish, 1.0f, 0.0f) == SHOAL_FISH_STATUS_ERR_UNINIT);
    CHECK(shoal_fish_command_stop(&fish) == SHOAL_FISH_STATUS_ERR_UNINIT);
    CHECK(shoal_fish_clear_coupling(&fish) == SHOAL_FISH_STATUS_ERR_UNINIT);
    CHECK(shoal_fish_set_battery(&fish, 5.0f) == SHOAL_FISH_STATUS_ERR_UNINIT);
    CHECK(shoal_fish_set_coupling(&fish, 1.0f, NULL, 0, SHOAL_FISH_ESTIMATOR_HOLD, 0) ==
          SHOAL_FISH_STATUS_ERR_UNINIT);
    shoal_fish_status(&fish, &s);
    CHECK(s.valid == 0);

    /* Defaults, and a failed first init leaves the storage uninitialised. */
    CHECK(shoal_fish_config_default(3, &base) == SHOAL_FISH_STATUS_OK);
    CHECK(base.id == 3 && base.host == 0 && base.control_period_us == 20000);
    CHECK(base.safe_kind == SHOAL_FISH_SAFE_KIND_STOP && base.phase_bits == 16);
    ShoalFishConfig bad = base;
    bad.id = 255;
    CHECK(shoal_fish_init(&fish, &bad) == SHOAL_FISH_STATUS_ERR_ID);
    CHECK(shoal_fish_reset(&fish, 1) == SHOAL_FISH_STATUS_ERR_UNINIT);

    /* Init. */
    CHECK(shoal_fish_init(&fish, &base) == SHOAL_FISH_STATUS_OK);
    CHECK(shoal_fish_storage_bytes() <= 8u * SHOAL_FISH_WORDS);
    CHECK(shoal_fish_storage_bytes() + 64u > 8u * SHOAL_FISH_WORDS);
    shoal_fish_status(&fish, &s);
    CHECK(s.valid == 1 && s.mode == SHOAL_FISH_MODE_IDLE && s.r[0] == 0.0f);

    /* One code per refused field; a refused init keeps the fish. */
    REFUSED(c.id = 255, SHOAL_FISH_STATUS_ERR_ID);
    REFUSED(c.host = c.id, SHOAL_FISH_STATUS_ERR_HOST);
    REFUSED(c.host = 255, SHOAL_FISH_STATUS_ERR_HOST);
    REFUSED(c.control_period_us = 99, SHOAL_FISH_STATUS_ERR_CONTROL_PERIOD);
    REFUSED(c.feedback_period_us = 100, SHOAL_FISH_STATUS_ERR_FEEDBACK_PERIOD);
    REFUSED(c.phase_period_us = 100, SHOAL_FISH_STATUS_ERR_PHASE_PERIOD);
    REFUSED(c.phase_offset_us = c.phase_period_us, SHOAL_FISH_STATUS_ERR_PHASE_OFFSET);
    REFUSED(c.phase_bits = 0, SHOAL_FISH_STATUS_ERR_PHASE_BITS);
    REFUSED(c.phase_bits = 17, SHOAL_FISH_STATUS_ERR_PHASE_BITS);
    REFUSED(c.heartbeat_ms = 0, SHOAL_FISH_STATUS_ERR_HEARTBEAT);
    REFUSED(c.link_timeout_ms = c.heartbeat_ms, SHOAL_FISH_STATUS_ERR_LINK_TIMEOUT);
    REFUSED(c.battery_v = 13.0f, SHOAL_FISH_STATUS_ERR_BATTERY);
    REFUSED(c.battery_v = NAN, SHOAL_FISH_STATUS_ERR_BATTERY);
    REFUSED(c.safe_kind = 7, SHOAL_FISH_STATUS_ERR_SAFE);
    REFUSED((c.safe_kind = SHOAL_FISH_SAFE_KIND_GAIT, c.safe_nu = NAN), SHOAL_FISH_STATUS_ERR_SAFE);
    REFUSED((c.safe_kind = SHOAL_FISH_SAFE_KIND_GAIT, c.safe_nu = 50.0f), SHOAL_FISH_STATUS_ERR_CPG);
    shoal_fish_status(&fish, &s);
    CHECK(s.valid == 1);
    {
        ShoalFishConfig c = base;
        c.safe_kind = SHOAL_FISH_SAFE_KIND_GAIT;
        c.safe_nu = 1.0f;
        c.safe_x = 0.0f;
        CHECK(shoal_fish_init(&fish, &c) == SHOAL_FISH_STATUS_OK);
        CHECK(shoal_fish_init(&fish, &base) == SHOAL_FISH_STATUS_OK);
    }

    /* Setters. */
    CHECK(shoal_fish_set_battery(&fish, 7.2f) == SHOAL_FISH_STATUS_OK);
    CHECK(shoal_fish_set_battery(&fish, -1.0f) == SHOAL_FISH_STATUS_ERR_BATTERY);
    const uint8_t nb[7] = {1, 2, 4, 5, 6, 7, 8};
    const uint8_t self_nb[2] = {1, 3};
    const uint8_t bcast_nb[1] = {255};
    CHECK(shoal_fish_set_coupling(&fish, 1.0f, nb, 7, SHOAL_FISH_ESTIMATOR_HOLD, 0) ==
          SHOAL_FISH_STATUS_ERR_TOO_MANY_NEIGHBOURS);
    CHECK(shoal_fish_set_coupling(&fish, 1.0f, self_nb, 2, SHOAL_FISH_ESTIMATOR_HOLD, 0) ==
          SHOAL_FISH_STATUS_ERR_NEIGHBOURS);
    CHECK(shoal_fish_set_coupling(&fish, 1.0f, bcast_nb, 1, SHOAL_FISH_ESTIMATOR_HOLD, 0) ==
          SHOAL_FISH_STATUS_ERR_NEIGHBOURS);
    CHECK(shoal_fish_set_coupling(&fish, 0.0f, nb, 2, SHOAL_FISH_ESTIMATOR_HOLD, 0) ==
          SHOAL_FISH_STATUS_ERR_FORMATION);
    CHECK(shoal_fish_set_coupling(&fish, 1.0f, nb, 2, 9, 0) == SHOAL_FISH_STATUS_ERR_ARGUMENT);
    CHECK(shoal_fish_set_coupling(&fish, 1.0f, NULL, 2, SHOAL_FISH_ESTIMATOR_HOLD, 0) ==
          SHOAL_FISH_STATUS_ERR_NULL);
    CHECK(shoal_fish_set_coupling(&fish, 1.0f, (const uint8_t *)&fish, 2,
                                  SHOAL_FISH_ESTIMATOR_HOLD, 0) == SHOAL_FISH_STATUS_ERR_ARGUMENT);
    {
        const uint8_t pair[2] = {2, 4};
        const float lags[2] = {0.5f, -1.0f};
        const float bad_lags[2] = {0.5f, 1.0f / 0.0f};
        CHECK(shoal_fish_set_lagged_coupling(&fish, 1.0f, pair, lags, 2,
                                             SHOAL_FISH_ESTIMATOR_HOLD, 0) == SHOAL_FISH_STATUS_OK);
        CHECK(shoal_fish_set_lagged_coupling(&fish, 1.0f, pair, bad_lags, 2,
                                             SHOAL_FISH_ESTIMATOR_HOLD, 0) == SHOAL_FISH_STATUS_ERR_ARGUMENT);
        CHECK(shoal_fish_set_lagged_coupling(&fish, 1.0f, pair, NULL, 2,
                                             SHOAL_FISH_ESTIMATOR_HOLD, 0) == SHOAL_FISH_STATUS_ERR_NULL);
        CHECK(shoal_fish_set_lagged_coupling(&fish, 1.0f, nb, lags, 7,
                                             SHOAL_FISH_ESTIMATOR_HOLD, 0) ==
              SHOAL_FISH_STATUS_ERR_TOO_MANY_NEIGHBOURS);
        CHECK(shoal_fish_set_lagged_coupling(&fish, 1.0f, pair, (const float *)((const char *)lags + 1), 1,
                                             SHOAL_FISH_ESTIMATOR_HOLD, 0) == SHOAL_FISH_STATUS_ERR_ARGUMENT);
        CHECK(shoal_fish_set_lagged_coupling(&fish, 1.0f, pair, (const float *)&fish, 1,
                                             SHOAL_FISH_ESTIMATOR_HOLD, 0) == SHOAL_FISH_STATUS_ERR_ARGUMENT);
        CHECK(shoal_fish_clear_coupling(&fish) == SHOAL_FISH_STATUS_OK);
    }
    CHECK(shoal_fish_set_coupling(&fish, 1.0f, nb, 6, SHOAL_FISH_ESTIMATOR_DEAD_RECKON, 2000) ==
          SHOAL_FISH_STATUS_OK);
    CHECK(shoal_fish_set_coupling(&fish, 1.5f, NULL, 0, SHOAL_FISH_ESTIMATOR_HOLD, 0) ==
          SHOAL_FISH_STATUS_OK);
    CHECK(shoal_fish_clear_coupling(&fish) == SHOAL_FISH_STATUS_OK);

    /* Gait commands from the board. */
    CHECK(shoal_fish_command_gait(&fish, 50.0f, 0.0f) == SHOAL_FISH_STATUS_ERR_REJECTED);
    CHECK(shoal_fish_command_gait(&fish, NAN, 0.0f) == SHOAL_FISH_STATUS_ERR_REJECTED);
    shoal_fish_status(&fish, &s);
    CHECK(s.mode == SHOAL_FISH_MODE_IDLE);
    CHECK(shoal_fish_command_gait(&fish, 1.5f, 0.2f) == SHOAL_FISH_STATUS_OK);
    shoal_fish_status(&fish, &s);
    CHECK(s.mode == SHOAL_FISH_MODE_SWIM && fabsf(s.cmd_nu - 1.5f) < 1e-6f);
    CHECK(fabsf(s.cmd_x - 0.2f) < 1e-6f);

    /* Overlapping buffers are refused. */
    t = shoal_fish_tick(&fish, 20000, tx, 10, tx + 5, 10);
    CHECK(t.status == SHOAL_FISH_STATUS_ERR_ARGUMENT);
    t = shoal_fish_tick(&fish, 20000, NULL, 0, (uint8_t *)&fish, sizeof tx);
    CHECK(t.status == SHOAL_FISH_STATUS_ERR_ARGUMENT);
    t = shoal_fish_tick(&fish, 20000, (const uint8_t *)&fish + 16, 4, tx, sizeof tx);
    CHECK(t.status == SHOAL_FISH_STATUS_ERR_ARGUMENT);

    /* Swim 4 s from the board: angles move, the measured frequency
     * approaches 1.5 Hz, frames go out (heartbeat, FEEDBACK, PHASE). */
    float lo = 1e9f, hi = -1e9f;
    size_t sent = 0;
    for (uint64_t k = 1; k <= 200; k++) {
        t = shoal_fish_tick(&fish, k * 20000u, NULL, 0, tx, sizeof tx);
        CHECK(t.status == SHOAL_FISH_STATUS_OK);
        CHECK(isfinite(t.angles[0]) && isfinite(t.angles[1]) && isfinite(t.angles[2]));
        if (k > 100) {
            lo = t.angles[0] < lo ? t.angles[0] : lo;
            hi = t.angles[0] > hi ? t.angles[0] : hi;
        }
        sent += t.tx_len;
    }
    CHECK(hi - lo > 0.1f);
    CHECK(sent > 0);
    shoal_fish_status(&fish, &s);
    CHECK(s.valid == 1 && s.mode == SHOAL_FISH_MODE_SWIM);
    CHECK(fabsf(s.nu - 1.5f) < 0.02f);
    CHECK(s.t_us == 200u * 20000u);
    CHECK(s.link.tx_packets > 0 && s.link.tx_dropped == 0 && s.queued == 0);
    CHECK(s.host_heard == 0 && s.host_link_up == 0 && s.host_last_heard_us == 0);

    /* A tiny transmit buffer: frames stay queued, none is cut. */
    t = shoal_fish_tick(&fish, 300u * 20000u, NULL, 0, tx, 3);
    CHECK(t.status == SHOAL_FISH_STATUS_OK && t.tx_len == 0);
    shoal_fish_status(&fish, &s);
    CHECK(s.queued > 0);
    t = shoal_fish_tick(&fish, 300u * 20000u, NULL, 0, tx, SHOAL_FISH_MAX_WIRE);
    CHECK(t.tx_len > 0 && t.tx_len <= SHOAL_FISH_MAX_WIRE);

    /* Heading hold: refused values, then a hold that steers from the
     * heading reading (target 1 rad to the left of the reading: X < 0),
     * saturated at the limit; off again gives the gait's X back. */
    CHECK(shoal_fish_set_heading(NULL, 0.0f) == SHOAL_FISH_STATUS_ERR_NULL);
    CHECK(shoal_fish_set_heading(&fish, NAN) == SHOAL_FISH_STATUS_ERR_HEADING);
    CHECK(shoal_fish_set_heading_hold(&fish, 0.0f, 0.0f, 0.5f) == SHOAL_FISH_STATUS_ERR_HEADING);
    CHECK(shoal_fish_set_heading_hold(&fish, 0.0f, 51.0f, 0.5f) == SHOAL_FISH_STATUS_ERR_HEADING);
    CHECK(shoal_fish_set_heading_hold(&fish, 0.0f, 1.0f, 1.5f) == SHOAL_FISH_STATUS_ERR_HEADING);
    CHECK(shoal_fish_set_heading_hold(&fish, NAN, 1.0f, 0.5f) == SHOAL_FISH_STATUS_ERR_HEADING);
    shoal_fish_status(&fish, &s);
    CHECK(s.heading_hold == 0);
    CHECK(shoal_fish_set_heading(&fish, 7.0f) == SHOAL_FISH_STATUS_OK); /* 7 - 2 pi */
    CHECK(shoal_fish_set_heading_hold(&fish, 7.0f + 1.0f, 2.0f, 0.5f) == SHOAL_FISH_STATUS_OK);
    t = shoal_fish_tick(&fish, 301u * 20000u, NULL, 0, tx, sizeof tx);
    CHECK(t.status == SHOAL_FISH_STATUS_OK);
    shoal_fish_status(&fish, &s);
    CHECK(s.heading_hold == 1 && fabsf(s.heading - (7.0f - 6.2831853f)) < 1e-5f);
    CHECK(fabsf(s.heading_error - 1.0f) < 1e-5f && fabsf(s.steer_x + 0.5f) < 1e-6f);
    CHECK(fabsf(s.cmd_x - 0.2f) < 1e-6f);
    CHECK(shoal_fish_clear_heading_hold(&fish) == SHOAL_FISH_STATUS_OK);
    CHECK(shoal_fish_clear_heading_hold(NULL) == SHOAL_FISH_STATUS_ERR_NULL);
    t = shoal_fish_tick(&fish, 302u * 20000u, NULL, 0, tx, sizeof tx);
    shoal_fish_status(&fish, &s);
    CHECK(s.heading_hold == 0 && s.steer_x == 0.0f && s.heading_error == 0.0f);

    /* A copy of the storage is an independent fish. */
    static ShoalFish copy;
    memcpy(&copy, &fish, sizeof fish);
    CHECK(shoal_fish_command_stop(&copy) == SHOAL_FISH_STATUS_OK);
    shoal_fish_status(&fish, &s);
    CHECK(s.mode == SHOAL_FISH_MODE_SWIM);
    shoal_fish_status(&copy, &s);
    CHECK(s.mode == SHOAL_FISH_MODE_IDLE);

    /* Stop, then reset. */
    CHECK(shoal_fish_command_stop(&fish) == SHOAL_FISH_STATUS_OK);
    shoal_fish_status(&fish, &s);
    CHECK(s.mode == SHOAL_FISH_MODE_IDLE);
    CHECK(shoal_fish_reset(&fish, 9) == SHOAL_FISH_STATUS_OK);
    shoal_fish_status(&fish, &s);
    CHECK(s.valid == 1 && s.t_us == 0 && s.link.tx_packets == 0);

    printf("abi_check: %d checks passed\n", checks);
    printf("storage: %zu of %u bytes\n", shoal_fish_storage_bytes(), 8u * SHOAL_FISH_WORDS);
    return 0;
}
