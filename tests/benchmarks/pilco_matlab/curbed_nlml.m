function [f, df] = curbed_nlml(lh, x, y, curb)
% Minus the log evidence of a GP with the SE-ARD kernel plus noise, at the log
% hyperparameters lh = (log l_1..D, log sigma_f, log sigma_n), and its gradient; plus the
% steep penalties (power 30) on length scales beyond curb.ls input standard deviations and
% on signal-to-noise ratios beyond curb.snr, the objective of pilco-matlab's hypCurb.m.
[n, D] = size(x);
ell = exp(lh(1:D)); sf2 = exp(2*lh(D+1)); sn2 = exp(2*lh(D+2));
xs = bsxfun(@rdivide, x, ell');
sq = bsxfun(@plus, sum(xs.^2, 2), sum(xs.^2, 2)') - 2*(xs*xs');
Kf = sf2*exp(-sq/2);
L = chol(Kf + sn2*eye(n))';
alpha = L'\(L\y);
f = 0.5*y'*alpha + sum(log(diag(L))) + 0.5*n*log(2*pi);
W = L'\(L\eye(n)) - alpha*alpha';
df = zeros(D+2, 1);
for d = 1:D
  df(d) = sum(sum(W.*(Kf.*bsxfun(@minus, xs(:,d), xs(:,d)').^2)))/2;
end
df(D+1) = sum(sum(W.*(2*Kf)))/2;
df(D+2) = sum(sum(W.*(2*sn2*eye(n))))/2;
p = 30; u = lh(1:D) - log(curb.std(:)); r = lh(D+1) - lh(D+2);
f = f + sum((u/log(curb.ls)).^p) + (r/log(curb.snr))^p;
df(1:D) = df(1:D) + p*u.^(p-1)/log(curb.ls)^p;
df(D+1) = df(D+1) + p*r^(p-1)/log(curb.snr)^p;
df(D+2) = df(D+2) - p*r^(p-1)/log(curb.snr)^p;
