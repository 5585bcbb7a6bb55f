// Prints the predicted windows a stylecast node publishes, decoded by stylecast's own
// transport (stylecast::transport): subject, first predicted frame, frames, joints and the
// position of the last joint (an end site: a hand or a foot) in the first predicted frame.
//   window_listener ENDPOINT [COUNT] [TIMEOUT_S]
// Exit codes: 0 COUNT windows received, 1 none within TIMEOUT_S (default 20), 2 bad arguments.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "stylecast/transport/codec.hpp"
#include "stylecast/transport/socket.hpp"

int main(int argc, char** argv) {
  if (argc < 2 || argc > 4) {
    std::fprintf(stderr, "usage: window_listener ENDPOINT [COUNT] [TIMEOUT_S]\n");
    return 2;
  }
  const int count = argc > 2 ? std::atoi(argv[2]) : 3;
  const double timeout_s = argc > 3 ? std::atof(argv[3]) : 20.0;
  if (count < 1 || !(timeout_s > 0)) {
    std::fprintf(stderr, "window_listener: COUNT must be >= 1 and TIMEOUT_S > 0\n");
    return 2;
  }
  namespace tr = stylecast::transport;
  tr::Context context;
  tr::Subscriber subscriber(context);
  subscriber.connect(argv[1]);
  subscriber.subscribe_prefix("prediction/");
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  int received = 0;
  while (received < count && std::chrono::steady_clock::now() < deadline) {
    auto message = subscriber.receive(std::chrono::milliseconds(100));
    if (!message || !*message) continue;  // nothing yet, or a message the codec refused
    const auto* window = std::get_if<stylecast::msgs::PredictedWindow>(&(*message)->message);
    if (!window) continue;
    // The codec validated it: 3 * joint_count * frame_count positions, frame-major.
    const int last = 3 * (static_cast<int>(window->frames().joint_count()) - 1);
    std::printf("%s first_frame %llu frames %u joints %u last_joint %.2f %.2f %.2f\n",
                window->header().subject_id().c_str(), static_cast<unsigned long long>(window->first_frame_index()),
                window->frames().frame_count(), window->frames().joint_count(), window->joint_positions(last),
                window->joint_positions(last + 1), window->joint_positions(last + 2));
    ++received;
  }
  return received >= count ? 0 : 1;
}
