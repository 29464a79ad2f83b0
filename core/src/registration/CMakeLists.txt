# adpro_registration: see registration.h
