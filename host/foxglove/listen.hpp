// Opening the listening socket of sai-host's Boost.Beast servers (the Foxglove WebSocket server
// and the web console, host/web/, which shares this plumbing): parse the address, open, reuse,
// bind and listen, with errors that name the server and the flag to change.
#pragma once

#include <boost/asio.hpp>
#include <cstdint>
#include <string>

#include "shared/error.hpp"

namespace sai::host::foxglove {

// `what` names the server in errors ("web console"), `flag` is its option prefix ("--web"), so
// a bad address says "--web-address 'x' is not an IP address" and a taken port says to choose
// another "--web-port".
inline Result<void> listen_on(boost::asio::ip::tcp::acceptor& acceptor, const std::string& address,
                              std::uint16_t port, const std::string& what,
                              const std::string& flag) {
  namespace net = boost::asio;
  boost::system::error_code ec;
  const auto addr = net::ip::make_address(address, ec);
  if (ec) {
    return make_error(ErrorCode::kInvalidArgument,
                      flag + "-address '" + address + "' is not an IP address");
  }
  const net::ip::tcp::endpoint ep(addr, port);
  acceptor.open(ep.protocol(), ec);
  if (!ec) acceptor.set_option(net::socket_base::reuse_address(true), ec);
  if (!ec) acceptor.bind(ep, ec);
  if (!ec) acceptor.listen(net::socket_base::max_listen_connections, ec);
  if (ec) {
    return make_error(ErrorCode::kIo, what + ": cannot listen on " + address + ":" +
                                          std::to_string(port) + " (" + ec.message() +
                                          "); choose another " + flag + "-port");
  }
  return {};
}

}  // namespace sai::host::foxglove
