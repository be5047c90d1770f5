//! The scene's method names as the core's enums: one `From` impl per choice. The scene enums carry
//! the TOML spelling (`snake_case`), the JSON Schema and the docs; the core's carry the behaviour.

use crate::format::{
    Advection, CouplingMethodKind, CouplingModeKind, DragIntegrationKind, KernelKind, PressureSolverKind,
    SplittingKind, TracerIntegrator, ViscosityTimeKind,
};
use fiberflow_core::coupling::{CouplingMethod, CouplingMode, DragIntegration, Kernel};
use fiberflow_core::fluid::crank_nicolson::ViscousTimeScheme;
use fiberflow_core::fluid::{AdvectionScheme, PressureSolver, Splitting};
use fiberflow_core::tracers::TracerIntegrator as CoreTracerIntegrator;

impl From<Advection> for AdvectionScheme {
    fn from(a: Advection) -> Self {
        match a {
            Advection::SemiLagrangian => AdvectionScheme::SemiLagrangian,
            Advection::SemiLagrangianCubic => AdvectionScheme::SemiLagrangianCubic,
            Advection::Maccormack => AdvectionScheme::MacCormack,
            Advection::Bfecc => AdvectionScheme::Bfecc,
            Advection::FosterMetaxas => AdvectionScheme::FosterMetaxas,
            Advection::Conservative => AdvectionScheme::Conservative,
            Advection::None => AdvectionScheme::None,
        }
    }
}

impl From<PressureSolverKind> for PressureSolver {
    fn from(k: PressureSolverKind) -> Self {
        match k {
            PressureSolverKind::Mgpcg => PressureSolver::Mgpcg,
            PressureSolverKind::Pcg => PressureSolver::Pcg,
            PressureSolverKind::Relaxation => PressureSolver::Relaxation,
        }
    }
}

impl From<ViscosityTimeKind> for ViscousTimeScheme {
    fn from(k: ViscosityTimeKind) -> Self {
        match k {
            ViscosityTimeKind::CrankNicolson => ViscousTimeScheme::CrankNicolson,
            ViscosityTimeKind::BackwardEuler => ViscousTimeScheme::BackwardEuler,
        }
    }
}

impl From<SplittingKind> for Splitting {
    fn from(k: SplittingKind) -> Self {
        match k {
            SplittingKind::HalfPressure => Splitting::HalfPressure,
            SplittingKind::Chorin => Splitting::Chorin,
        }
    }
}

impl From<KernelKind> for Kernel {
    fn from(k: KernelKind) -> Self {
        match k {
            KernelKind::Trilinear => Kernel::Trilinear,
            KernelKind::Peskin4 => Kernel::Peskin4,
        }
    }
}

impl From<CouplingModeKind> for CouplingMode {
    fn from(k: CouplingModeKind) -> Self {
        match k {
            CouplingModeKind::TwoWay => CouplingMode::TwoWay,
            CouplingModeKind::OneWay => CouplingMode::OneWay,
            CouplingModeKind::Off => CouplingMode::Off,
        }
    }
}

impl From<CouplingMethodKind> for CouplingMethod {
    fn from(k: CouplingMethodKind) -> Self {
        match k {
            CouplingMethodKind::Drag => CouplingMethod::Drag,
            CouplingMethodKind::ImmersedBoundary => CouplingMethod::ImmersedBoundary,
        }
    }
}

impl From<DragIntegrationKind> for DragIntegration {
    fn from(k: DragIntegrationKind) -> Self {
        match k {
            DragIntegrationKind::Exponential => DragIntegration::Exponential,
            DragIntegrationKind::ExponentialWithForces => DragIntegration::ExponentialWithForces,
            DragIntegrationKind::Explicit => DragIntegration::Explicit,
        }
    }
}

impl From<TracerIntegrator> for CoreTracerIntegrator {
    fn from(k: TracerIntegrator) -> Self {
        match k {
            TracerIntegrator::Rk2 => CoreTracerIntegrator::Rk2,
            TracerIntegrator::Rk3 => CoreTracerIntegrator::Rk3,
        }
    }
}
