#include "coupler/message.hpp"
// Implemented with the codec (see coupler/PROTOCOL.md).
