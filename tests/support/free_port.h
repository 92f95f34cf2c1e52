// TCP ports for the servers a test starts on 127.0.0.1.
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

namespace hair::testing {

// True when a TCP socket can bind 127.0.0.1:port now.
inline bool TcpPortFree(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return false;
  const int one = 1;
  ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(uint16_t(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  const bool ok = ::bind(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a) == 0;
  ::close(fd);
  return ok;
}

// The first of `count` consecutive ports that are free now, from 20000 to 32767: below Linux's
// ephemeral range (32768-60999), where every outgoing connection on the machine takes its local
// port, so a port a test picks there can be taken by another test's client at any moment. The
// search starts at a place drawn from the process id, so tests that run at once start apart.
inline int FreeTcpPorts(int count) {
  constexpr int kLow = 20000, kHigh = 32767;
  const int span = kHigh - kLow - count;
  const int start = int(::getpid() % span);
  for (int k = 0; k < span; ++k) {
    const int base = kLow + (start + k * 7) % span;
    bool all = true;
    for (int i = 0; i < count && all; ++i) all = TcpPortFree(base + i);
    if (all) return base;
  }
  return kLow + start;  // none found free: the server's bind error will say so
}

}  // namespace hair::testing
