#pragma once
// Clean shutdown of the long-running processes (stylecast-node, -sim, proxy, topic tools): SIGINT and
// SIGTERM only set a flag, which the main loop polls; the node then finishes the window in
// flight and publishes a last status, the sim its frame, and both exit 0.
#include <atomic>

namespace stylecast {

/// Installs the SIGINT and SIGTERM handlers that set stop_requested(). Each handler runs once:
/// a second signal of the same kind ends the process at once (a stuck shutdown can be cut).
void install_stop_handlers();
/// Set by SIGINT or SIGTERM once install_stop_handlers() has run.
const std::atomic<bool>& stop_requested();

}  // namespace stylecast
