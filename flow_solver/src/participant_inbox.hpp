#pragma once
// The receive side both fluid participants (steady and transient) share: wait for the next
// POROSITY, answer cosim's BYE, and refuse anything else with ERROR without ending the run.

#include "coupler/message.hpp"
#include "coupler/transport.hpp"

#include <optional>
#include <string>

namespace flow {

/// The next POROSITY, or nothing once cosim said BYE (answered here with BYE reason=done).
inline std::optional<coupler::Message> next_porosity(coupler::Link& link, const std::string& name) {
  while (true) {
    coupler::Message m = link.receive();
    if (m.type == coupler::MessageType::Bye) {
      coupler::Message bye(coupler::MessageType::Bye, name);
      bye.set("reason", std::string("done"));
      link.send(bye);
      return std::nullopt;
    }
    if (m.type == coupler::MessageType::Porosity)
      return m;
    link.send_error("unexpected", std::string(coupler::to_string(m.type)) +
                                      " where POROSITY or BYE was expected");
  }
}

} // namespace flow
