#include "nirtrack/common/signals.h"

#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <condition_variable>
#include <cstdlib>
#include <mutex>
#include <thread>

namespace nirtrack {

namespace {
std::atomic<bool> g_stop{false};
std::atomic<int> g_signal{0};
std::mutex g_mutex;
std::condition_variable g_cv;
}  // namespace

void request_stop() {
    {
        std::lock_guard<std::mutex> lock(g_mutex);
        g_stop = true;
    }
    g_cv.notify_all();
}

void install_stop_signals() {
    static std::once_flag once;
    std::call_once(once, [] {
        sigset_t set;
        sigemptyset(&set);
        sigaddset(&set, SIGINT);
        sigaddset(&set, SIGTERM);
        sigaddset(&set, SIGHUP);
        pthread_sigmask(SIG_BLOCK, &set, nullptr);
        std::thread([set] {
            for (;;) {
                int sig = 0;
                if (sigwait(&set, &sig) != 0) continue;
                if (g_stop.load()) _exit(130);  // second signal: give up on a clean stop
                g_signal = sig;
                request_stop();
            }
        }).detach();
    });
}

bool stop_requested() {
    return g_stop.load();
}
int stop_signal() {
    return g_signal.load();
}

bool wait_for_stop(std::chrono::nanoseconds timeout) {
    std::unique_lock<std::mutex> lock(g_mutex);
    return g_cv.wait_for(lock, timeout, [] { return g_stop.load(); });
}

}  // namespace nirtrack
