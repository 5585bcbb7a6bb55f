#pragma once
// A loopback TCP port for servers that take a port number, not tcp://...:* (c10d's TCPStore).
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

namespace stylecast::test {

/// A port nobody listens on now: bound to port 0, read back, released.
inline int free_tcp_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return 0;
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t n = sizeof a;
  int port = 0;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 &&
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &n) == 0)
    port = ntohs(a.sin_port);
  ::close(fd);
  return port;
}

}  // namespace stylecast::test
