// A participant for the transport tests: connects with a Link, answers MESH with READY (the
// hash it computed itself) and echoes every other message back with its own name as sender,
// arrays and fields untouched, so the Hub can compare bytes across languages. BYE ends it.
//
// Sample runs (the tests in tests/protocol do these):
//   scp_echo_peer --cosim ipc:///tmp/x.ipc --name fluid
//   scp_echo_peer --cosim tcp://127.0.0.1:5555 --name fluid --slow-seconds 0.6
//   scp_echo_peer --cosim ... --name fluid --hang-at-message 2     (SIGSTOPs itself)
#include "coupler/coupling_mesh.hpp"
#include "coupler/transport.hpp"

#include <CLI/CLI.hpp>

#include <csignal>
#include <iostream>
#include <thread>

int main(int argc, char** argv) {
  CLI::App app{"SCP echo peer (test double)"};
  std::string endpoint, name = "echo", role = "fluid";
  double slow = 0.0;
  int hang_at = -1;
  app.add_option("--cosim", endpoint, "cosim endpoint")->required();
  app.add_option("--name", name, "participant name");
  app.add_option("--role", role, "dem | fluid");
  app.add_option("--slow-seconds", slow, "s to sleep before each echo (heartbeats continue)");
  app.add_option("--hang-at-message", hang_at, "SIGSTOP itself on the K-th message (0-based)");
  CLI11_PARSE(app, argc, argv);

  try {
    coupler::Link link(endpoint, name, role);
    link.handshake({{"echo", "1"}});
    for (int count = 0;; ++count) {
      coupler::Message m = link.receive();
      if (m.type == coupler::MessageType::Bye) {
        link.send(coupler::Message(coupler::MessageType::Bye, name));
        return 0;
      }
      if (count == hang_at) {
        std::raise(SIGSTOP);
      }
      if (slow > 0) {
        std::this_thread::sleep_for(std::chrono::duration<double>(slow));
      }
      if (m.type == coupler::MessageType::Mesh) {
        coupler::Message ready(coupler::MessageType::Ready, name);
        ready.set("hash", coupler::mesh_hash_hex(coupler::read_mesh_message(m)));
        link.send(ready);
        continue;
      }
      m.sender = name;
      link.send(m);
    }
  } catch (const std::exception& e) {
    std::cerr << "scp_echo_peer " << name << ": " << e.what() << "\n";
    return 3;
  }
}
