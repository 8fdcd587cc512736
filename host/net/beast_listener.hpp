// BeastListener: the server lifecycle that sai-host's Boost.Beast servers (the Foxglove WebSocket
// server, host/foxglove/, and the web console, host/web/) share: one io_context run by its own
// named thread, a listening acceptor that hands each connection to the server, and a shutdown
// that runs the server's own closing steps on that thread before it is joined.
//
// Lifecycle: listen() (errors name the server and the flag to change), accept(), start(); then
// the server posts all its socket work to io(); stop() (or the destructor) closes the acceptor,
// runs `close_sessions` on the io thread, stops the io_context and joins the thread. Nothing of
// this blocks a caller's thread except stop(), which waits for the io thread to finish.
#pragma once

// Before Boost.Asio: Boost 1.74's asio/awaitable.hpp uses std::exchange without including it.
#include <utility>

#include <boost/asio.hpp>
#include <cstdint>
#include <functional>
#include <string>
#include <thread>

#include "shared/error.hpp"

namespace sai::host::net {

class BeastListener {
 public:
  BeastListener() = default;
  BeastListener(const BeastListener&) = delete;
  BeastListener& operator=(const BeastListener&) = delete;
  ~BeastListener();  // stop() with no closing steps of the server's, if it was not stopped

  // Opens, binds and listens on address:port (0: an ephemeral port; port() tells which). `what`
  // names the server in errors ("web console"), `flag` is its option prefix ("--web"): a bad
  // address says "--web-address 'x' is not an IP address", a taken port to choose another
  // "--web-port".
  Result<void> listen(const std::string& address, std::uint16_t port, const std::string& what,
                      const std::string& flag);
  std::uint16_t port() const { return port_; }

  // Accepts connections until stop(): each one goes to `on_connection` on the io thread.
  void accept(std::function<void(boost::asio::ip::tcp::socket)> on_connection);
  // Runs the io_context on a new thread named `thread_name` (at most 15 characters).
  void start(const char* thread_name);
  // Closes the acceptor, runs `close_sessions` (cancel timers, close every session) on the io
  // thread, stops the io_context and joins the thread. Idempotent.
  void stop(const std::function<void()>& close_sessions = {});

  boost::asio::io_context& io() { return io_; }

 private:
  void accept_next();

  boost::asio::io_context io_{1};
  boost::asio::ip::tcp::acceptor acceptor_{io_};
  std::function<void(boost::asio::ip::tcp::socket)> on_connection_;
  std::thread thread_;
  std::uint16_t port_ = 0;  // bound port, fixed before the thread starts
};

}  // namespace sai::host::net
