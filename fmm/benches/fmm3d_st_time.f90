! Times FMM3D's stfmm3d on N uniform random points in the unit cube (potential at the sources only).
! Usage: st_time N EPS KERNEL(1 stokeslet, 2 stresslet); prints "time <seconds>".
program st_time
  use omp_lib
  implicit none
  integer*8 :: n, nd, ier, ntarg, i
  integer*8 :: ifst, ifsl, ifrot, ifdb, ifpp, ifppt
  real*8 :: eps, t0, t1, s
  real*8, allocatable :: src(:,:), f(:,:), nv(:,:), pot(:,:), pre(:), grad(:,:,:)
  real*8 :: targ(3,1), pottarg(3,1), pretarg(1), gradtarg(3,3,1)
  character(len=64) :: arg
  integer :: kern
  call get_command_argument(1, arg); read(arg,*) n
  call get_command_argument(2, arg); read(arg,*) eps
  call get_command_argument(3, arg); read(arg,*) kern
  allocate(src(3,n), f(3,n), nv(3,n), pot(3,n), pre(n), grad(3,3,n))
  call random_number(src)
  call random_number(f); f = 2*f - 1
  call random_number(nv); nv = 2*nv - 1
  do i = 1, n
    s = sqrt(sum(nv(:,i)**2)); nv(:,i) = nv(:,i)/s
  end do
  nd = 1; ntarg = 0; ifrot = 0; ifdb = 0; ifpp = 1; ifppt = 0
  if (kern == 1) then
    ifst = 1; ifsl = 0
  else
    ifst = 0; ifsl = 1
  end if
  t0 = omp_get_wtime()
  call stfmm3d(nd, eps, n, src, ifst, f, ifsl, f, nv, ifrot, f, nv, ifdb, f, nv, &
       ifpp, pot, pre, grad, ntarg, targ, ifppt, pottarg, pretarg, gradtarg, ier)
  t1 = omp_get_wtime()
  print '(a,f12.6,a,i0,a,i0)', 'time ', t1 - t0, ' ier ', ier, ' threads ', omp_get_max_threads()
end program st_time
