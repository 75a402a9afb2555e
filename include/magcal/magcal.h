// Umbrella header: the whole public API of magcal.
#ifndef MAGCAL_MAGCAL_H_
#define MAGCAL_MAGCAL_H_

#include "magcal/allan.h"
#include "magcal/calibration.h"
#include "magcal/closed_form.h"
#include "magcal/crlb.h"
#include "magcal/csv.h"
#include "magcal/current_compensation.h"
#include "magcal/ellipsoid_fit.h"
#include "magcal/error.h"
#include "magcal/firmware_export.h"
#include "magcal/fit.h"
#include "magcal/flight_log.h"
#include "magcal/geomagnetic.h"
#include "magcal/imu_fit.h"
#include "magcal/mounting.h"
#include "magcal/nonlinearity.h"
#include "magcal/pipeline.h"
#include "magcal/planar_fit.h"
#include "magcal/recording.h"
#include "magcal/simulator.h"
#include "magcal/sphere_coverage.h"
#include "magcal/static_detect.h"
#include "magcal/step_noise.h"
#include "magcal/sweep_data.h"
#include "magcal/turntable_fit.h"
#include "magcal/warning.h"

#endif  // MAGCAL_MAGCAL_H_
