#pragma once
// The ZeroMQ context behind transport::Context, for the transport's own sources (socket.cpp,
// security.cpp): the ZAP authenticator binds its handler in the sockets' context.
#include <zmq.hpp>

namespace stylecast::transport::detail {

struct ContextState {
  zmq::context_t context;
};

}  // namespace stylecast::transport::detail
