// SIGINT/SIGTERM handling for services.
//
// Call install_stop_signals() first thing in main, before any thread exists
// (DDS creates threads): it blocks SIGINT, SIGTERM and SIGHUP in every thread
// and starts one thread that waits for them with sigwait, so no code runs in
// signal context. After that, stop_requested() turns true and
// wait_for_stop() returns early. A second signal while stopping exits at once
// (code 130), for a service stuck in shutdown.
#pragma once

#include <chrono>

namespace nirtrack {

void install_stop_signals();
bool stop_requested();
// Sleeps up to `timeout`; returns true if a stop was requested.
bool wait_for_stop(std::chrono::nanoseconds timeout);
// Requests a stop from inside the process (as a signal would).
void request_stop();
// The signal that caused the stop, or 0.
int stop_signal();

}  // namespace nirtrack
