// Found first on the include path of the pure-header check: a pure dsh header
// that includes GLM fails to compile. Only dsh/scene/* (dsh::scene) may.
#error "a pure dsh header included <glm/glm.hpp>; only dsh/scene/* may"
