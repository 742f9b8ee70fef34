Cd
[Gm,Pm,Wcg,Wcp]=margin(Cd*c2d(G,Ts,'zoh'))
[Gm,Pm,Wcg,Wcp]=margin(Cc*c2d(G,Ts,'zoh'))
